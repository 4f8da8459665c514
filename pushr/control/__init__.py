"""Decentralized controllers: one interface (:mod:`.base`), the tracking reference (:mod:`.reference`),
the paper's sampling MPC, the NH-TTC local controller and formal MPCs (CasADi NMPC, OSQP LTV-MPC)."""
