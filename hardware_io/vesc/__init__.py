"""The VESC motor controller: the serial protocol (:mod:`.protocol`) and MuSHR's calibration (:mod:`.calibration`).

Written here because PyPI's ``pyvesc`` 1.0.5 imports a module its declared dependency no longer provides and
decodes only old firmware's COMM_GET_VALUES.
"""
