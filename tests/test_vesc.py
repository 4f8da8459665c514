"""The VESC codec (hardware_io.vesc): known byte strings, the streaming decoder's resynchronization, telemetry,
and MuSHR's calibration."""

from __future__ import annotations

import binascii
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware_io.vesc.calibration import CalibrationError, VescCalibration, load_calibration
from hardware_io.vesc.protocol import (
    FrameDecoder,
    VescProtocolError,
    VescValues,
    crc16,
    decode_values,
    encode_frame,
    encode_values,
    get_values,
    set_rpm,
    set_servo_pos,
)

VALUES = VescValues(
    temp_fet=31.5,
    temp_motor=28.2,
    avg_motor_current=1.25,
    avg_input_current=0.5,
    avg_id=-0.01,
    avg_iq=1.2,
    duty_now=0.125,
    rpm=-1400.0,
    v_in=11.9,
    amp_hours=0.0123,
    amp_hours_charged=0.0001,
    watt_hours=0.1465,
    watt_hours_charged=0.0012,
    tachometer=-12345,
    tachometer_abs=23456,
    fault_code=0,
    pid_pos_now=123.456789,
    controller_id=7,
    temp_mos1=30.1,
    temp_mos2=30.2,
    temp_mos3=30.3,
    avg_vd=-0.123,
    avg_vq=2.345,
    status=1,
)


def test_known_frames() -> None:
    assert encode_frame(set_rpm(3000)) == bytes.fromhex("02 05 08 00 00 0b b8 f8 04 03")
    assert crc16(bytes.fromhex("08 00 00 0b b8")) == 0xF804 == binascii.crc_hqx(bytes.fromhex("08 00 00 0b b8"), 0)
    assert set_rpm(-1400) == bytes([8]) + struct.pack(">i", -1400)
    assert set_servo_pos(0.5) == bytes.fromhex("0c 01 f4") and set_servo_pos(0.0) == bytes.fromhex("0c 00 00")
    assert encode_frame(get_values()) == bytes([2, 1, 4]) + struct.pack(">H", binascii.crc_hqx(b"\x04", 0)) + b"\x03"
    long = encode_frame(bytes(300))
    assert long[:3] == bytes([3, 1, 44]) and len(long) == 3 + 300 + 3
    with pytest.raises(VescProtocolError):
        set_servo_pos(1.2)
    with pytest.raises(VescProtocolError):
        encode_frame(b"")


def test_decoder_skips_garbage_rejects_bad_crcs_and_recovers() -> None:
    good = [set_rpm(3000), set_servo_pos(0.42), encode_values(VALUES), bytes(300)]
    frames = [encode_frame(p) for p in good]
    corrupted = bytearray(frames[1])
    corrupted[4] ^= 0x40  # a flipped payload bit: the CRC no longer matches
    stream = b"\x00\xff\x02" + frames[0] + bytes(corrupted) + b"\x03\x99garbage" + frames[1] + frames[2] + frames[3]
    decoder = FrameDecoder()
    # Fed byte by byte, as a serial port may deliver it.
    out = [p for i in range(len(stream)) for p in decoder.feed(stream[i : i + 1])]
    assert out == good
    assert decoder.bad_frames >= 1 and decoder.garbage_bytes > 0 and decoder.frames == 4
    # A truncated frame followed by a good one: the good one is still found.
    decoder = FrameDecoder()
    assert decoder.feed(frames[0][:5] + frames[1]) == [good[1]]


@settings(max_examples=200, deadline=None)
@given(
    payloads=st.lists(st.binary(min_size=1, max_size=300), min_size=1, max_size=5),
    noise=st.lists(st.binary(max_size=12), min_size=6, max_size=6),
    chunk=st.integers(min_value=1, max_value=64),
)
def test_decoder_finds_every_frame_between_noise(payloads: list[bytes], noise: list[bytes], chunk: int) -> None:
    # Noise without start bytes cannot be mistaken for a frame; every frame must come out, in order.
    clean = [bytes(b for b in n if b not in (2, 3)) for n in noise]
    stream = b"".join(clean[i % len(clean)] + encode_frame(p) for i, p in enumerate(payloads))
    decoder = FrameDecoder(max_payload=1024)
    out = [p for i in range(0, len(stream), chunk) for p in decoder.feed(stream[i : i + chunk])]
    assert out == payloads


def test_get_values_round_trip_and_firmware_versions() -> None:
    payload = encode_values(VALUES)
    assert len(payload) == 74  # id + 72 bytes (firmware 5) + status (firmware 6)
    decoded = decode_values(payload)
    for name in VescValues.__dataclass_fields__:
        assert getattr(decoded, name) == pytest.approx(getattr(VALUES, name), abs=1e-6), name
    firmware5 = decode_values(payload[:-1])
    assert firmware5.status is None and firmware5.rpm == -1400.0
    with pytest.raises(VescProtocolError, match="too short"):
        decode_values(payload[:54])  # firmware 3's reply ends after the fault code
    with pytest.raises(VescProtocolError, match="not a COMM_GET_VALUES"):
        decode_values(set_rpm(1))


def test_calibration_maps_and_clamps(tmp_path: Path) -> None:
    cal = VescCalibration()
    assert cal.erpm(0.4) == -1400 and cal.erpm(2.0) == -3250 and cal.erpm(-2.0) == 3250
    assert cal.servo(0.0) == pytest.approx(0.5) and cal.servo(0.1) == pytest.approx(0.58)
    assert cal.servo(1.0) == pytest.approx(0.85) and cal.servo(-1.0) == pytest.approx(0.15)
    assert cal.speed(-1400) == pytest.approx(0.4) and cal.steering(0.58) == pytest.approx(0.1)
    path = tmp_path / "car1.yaml"
    path.write_text("format: pushr-vesc-calibration/1\nspeed_to_erpm_gain: -4000\nservo_max: 0.9\n")
    loaded = load_calibration(path)
    assert loaded.speed_to_erpm_gain == -4000.0 and loaded.servo_max == 0.9 and loaded.servo_min == 0.15
    for text, field in (
        ("format: pushr-vesc-calibration/1\nspeed_gain: 1\n", "speed_gain"),
        ("format: other\n", "format"),
        ("format: pushr-vesc-calibration/1\nservo_min: 0.9\n", "servo_min"),
        ("format: pushr-vesc-calibration/1\nspeed_to_erpm_gain: 0\n", "speed_to_erpm_gain"),
        ("format: pushr-vesc-calibration/1\nerpm_max: fast\n", "erpm_max"),
    ):
        path.write_text(text)
        with pytest.raises(CalibrationError) as info:
            load_calibration(path)
        assert str(info.value).startswith(field) and "\n" not in str(info.value)
