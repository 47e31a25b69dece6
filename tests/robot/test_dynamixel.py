"""The Dynamixel driver against the Protocol 2.0 emulator on a pseudo-terminal.

The real ``dynamixel-sdk`` (its PortHandler opens the pty with pyserial; nothing patched)
talks to :mod:`tests.robot.dxl_emulator`; the emulator decodes every packet, so the goal
positions the driver sent are compared with the plan through the calibration written out
here, independently of :mod:`conebot.robot.dxl_table`. The emulator, the driver and the test
share one :class:`~conebot.robot.clock.ManualClock`: the watchdog and the physics run in
step with the commands (``Bus.sync`` before the clock moves on: a sync write gets no status
packet, so the driver returns before the bus has read it), and no assertion depends on the
machine's speed.
"""

from __future__ import annotations

import dataclasses
import math
import os
import select
import sys
import threading
import tty
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.errors import InputError
from conebot.planning import Cell, Plan, plan_order
from conebot.robot.clock import ManualClock
from conebot.robot.driver import DriverError

pytest.importorskip("termios")  # the emulator needs a POSIX pseudo-terminal
from tests.robot.dxl_emulator import (
    ERR_ACCESS,
    ERR_CRC,
    ERR_LIMIT,
    GARBLE_ALWAYS,
    HEADER,
    PING,
    READ,
    SYNC_READ,
    WRITE,
    Bus,
    crc16,
    packet,
    stuff,
    unstuff,
)

sdk = pytest.importorskip("dynamixel_sdk")
from conebot.robot.dynamixel import DynamixelDriver  # noqa: E402

IDS = [1, 2, 3, 4]
COMPACT_MODELS = {1: 1120, 2: 1120, 3: 1120, 4: 1020}  # XM540-W270 × 3, XM430-W350


@pytest.fixture(scope="module")
def cell() -> Cell:
    return load_cell("compact")


@pytest.fixture(scope="module")
def plan(cell: Cell) -> Plan:
    return plan_order(["vanilla", "chocolate", "mango"], cell)


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()


@pytest.fixture
def bus(clock: ManualClock) -> Iterator[Bus]:
    with Bus(IDS, COMPACT_MODELS, clock=clock.now) as b:
        yield b


@pytest.fixture
def driver(cell: Cell, bus: Bus, clock: ManualClock) -> Iterator[DynamixelDriver]:
    with DynamixelDriver(cell, bus.port, clock=clock) as d:
        yield d


def expected_ticks(q: np.ndarray, cell: Cell) -> list[int]:
    """The calibration as the cell's documentation states it, per joint."""
    p = cell.driver
    return [
        round(2048 + p.direction[j] * p.gear[j] * (q[j] - p.zero_offset[j]) * 4096 / (2 * math.pi))
        for j in range(4)
    ]


def calibrated(cell: Cell) -> Cell:
    """A cell with offsets, reversed joints and gears; limits narrowed to ±120° so that the
    range fits one motor turn (the compact order stays within ±90°)."""
    lim = dataclasses.replace(
        cell.arm.limits,
        position_min=(math.radians(-120),) * 4,
        position_max=(math.radians(120),) * 4,
    )
    drv = dataclasses.replace(
        cell.driver,
        zero_offset=tuple(map(math.radians, (10, -15, 5, 20))),
        direction=(-1, 1, -1, 1),
        gear=(1.25, 1.0, 1.2, 1.0),
    )
    return dataclasses.replace(cell, arm=dataclasses.replace(cell.arm, limits=lim), driver=drv)


# -- the emulator's own wire format, against the e-manual's worked packets -----------------


def test_crc_and_packets_match_the_manuals_examples() -> None:
    assert crc16(b"123456789") == 0xFEE8  # CRC-16/BUYPASS: polynomial 0x8005, MSB first
    assert packet(1, bytes([PING])).hex(" ") == "ff ff fd 00 01 03 00 01 19 4e"
    status = packet(1, bytes([0x55, 0x00, 0x06, 0x04, 0x26]))  # XM430-W210, firmware 38
    assert status.hex(" ") == "ff ff fd 00 01 07 00 55 00 06 04 26 65 5d"
    raw = bytes([0x03, 0xFF, 0xFF, 0xFD, 0x01])
    assert stuff(raw) == bytes([0x03, 0xFF, 0xFF, 0xFD, 0xFD, 0x01])
    assert unstuff(stuff(raw)) == raw


def test_a_stuffed_goal_position_reaches_the_servo_unstuffed(bus: Bus) -> None:
    port, ph = sdk.PortHandler(bus.port), sdk.PacketHandler(2.0)
    port.setBaudRate(1_000_000)
    # goal 0x00FDFFFF is out of any limit, but its bytes FF FF FD need stuffing on the wire
    result, error = ph.write4ByteTxRx(port, 1, 116, 0x00FDFFFF)
    port.closePort()
    assert result == sdk.COMM_SUCCESS and error == ERR_LIMIT
    assert bus.log[-1].params == bytes([116, 0, 0xFF, 0xFF, 0xFD, 0x00])


def test_the_eeprom_and_goal_rules_of_the_control_table(bus: Bus) -> None:
    port, ph = sdk.PortHandler(bus.port), sdk.PacketHandler(2.0)
    port.setBaudRate(1_000_000)
    try:
        assert ph.write4ByteTxRx(port, 2, 48, 3000) == (sdk.COMM_SUCCESS, 0)  # torque off
        assert ph.write1ByteTxRx(port, 2, 64, 1) == (sdk.COMM_SUCCESS, 0)
        assert ph.write4ByteTxRx(port, 2, 48, 3500) == (sdk.COMM_SUCCESS, ERR_ACCESS)
        assert ph.write4ByteTxRx(port, 2, 116, 3001) == (sdk.COMM_SUCCESS, ERR_LIMIT)
        assert ph.write4ByteTxRx(port, 2, 132, 5) == (sdk.COMM_SUCCESS, ERR_ACCESS)  # present
        assert ph.read4ByteTxRx(port, 2, 48) == (3000, sdk.COMM_SUCCESS, 0)
    finally:
        port.closePort()


def test_a_packet_with_a_bad_crc_gets_a_crc_error_status(bus: Bus) -> None:
    bad = bytearray(packet(3, bytes([PING])))
    bad[-1] ^= 0x01
    port, ph = sdk.PortHandler(bus.port), sdk.PacketHandler(2.0)
    port.setBaudRate(1_000_000)
    try:
        port.writePort(bytes(bad))
        port.setPacketTimeout(11)
        reply, result = ph.rxPacket(port, False)
    finally:
        port.closePort()
    assert result == sdk.COMM_SUCCESS and reply[4] == 3 and reply[8] == ERR_CRC
    assert not bus.log[-1].crc_ok


# -- connect: identification, configuration, bad ports -------------------------------------


def test_connect_identifies_configures_and_arms_the_watchdog(
    driver: DynamixelDriver, bus: Bus
) -> None:
    for j, sid in enumerate(IDS):
        s = bus.servos[sid]
        assert s.get(11, 1) == 3  # position mode
        assert s.get(48, 4) == driver.positions_max[j] == 4040
        assert s.get(52, 4) == driver.positions_min[j] == 56
        assert s.get(98, 1) == 5  # 0.1 s in 20 ms units
        assert not s.torque  # connecting leaves the torque as found
    assert bus.count(PING) == 4
    state = driver.read()
    assert state.faults == () and not state.torque_on
    np.testing.assert_allclose(state.q, 0.0)  # the servos start at the middle tick


def test_a_second_connect_writes_no_eeprom(
    cell: Cell, driver: DynamixelDriver, bus: Bus, clock: ManualClock
) -> None:
    driver.close()
    before = len(bus.log)
    with DynamixelDriver(cell, bus.port, clock=clock):
        pass
    eeprom = [i for i in bus.log[before:] if i.instruction == WRITE and i.params[0] < 64]
    assert eeprom == []


def test_a_wrong_model_number_names_the_joint_and_both_models(
    cell: Cell, clock: ManualClock
) -> None:
    with Bus(IDS, {**COMPACT_MODELS, 3: 1020}, clock=clock.now) as b:
        with pytest.raises(
            DriverError,
            match=r"joint 3 \(id 3\) is model number 1020 "
            r"\(XM430-W350\); .*driver.models\) says XM540-W270 \(model number "
            r"1120\)",
        ):
            DynamixelDriver(cell, b.port, clock=clock).connect()


def test_an_absent_port_is_named(cell: Cell, tmp_path: Path) -> None:
    port = str(tmp_path / "ttyUSB9")
    with pytest.raises(DriverError, match=rf"serial port '{port}' does not exist"):
        DynamixelDriver(cell, port).connect()


def test_a_regular_file_is_not_a_serial_port(cell: Cell, tmp_path: Path) -> None:
    path = tmp_path / "notes.txt"
    path.write_text("not a bus")
    with pytest.raises(DriverError, match=r"notes.txt' is not a serial device: it is a regular"):
        DynamixelDriver(cell, str(path)).connect()


def _far_end(
    answer: bytes | None,
) -> tuple[str, list[bytes], threading.Event, threading.Thread, int]:
    """A pty whose far end answers every write with ``answer`` (None: reads, says nothing)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    heard: list[bytes] = []
    stop = threading.Event()

    def serve() -> None:
        while True:
            if select.select([master], [], [], 0.005)[0]:
                heard.append(os.read(master, 4096))
                if answer is not None:
                    os.write(master, answer)
            elif stop.is_set():  # stopped, and nothing more to read
                break
        os.close(master)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    return os.ttyname(slave), heard, stop, thread, slave


@pytest.mark.parametrize(
    "answer",
    [None, b"$GPGGA,123519,4807.038,N*47\r\n", HEADER * 3],
    ids=["silent", "text", "headers only"],
)
def test_a_port_that_is_not_a_dynamixel_bus_fails_after_three_pings(
    cell: Cell, answer: bytes | None
) -> None:
    port, heard, stop, thread, slave = _far_end(answer)
    try:
        with pytest.raises(
            DriverError,
            match=r"no answer from joint 1 \(id 1\) to a ping after "
            r"3 tries: .*is .* a Dynamixel bus at 1000000 bit/s",
        ):
            DynamixelDriver(cell, port).connect()
    finally:
        stop.set()
        thread.join()
        os.close(slave)
    assert b"".join(heard).count(HEADER) == 3  # bounded: three pings, then it gave up


def test_a_servo_that_does_not_answer_is_named(cell: Cell, bus: Bus, clock: ManualClock) -> None:
    bus.servos[2].silent = True
    with pytest.raises(
        DriverError,
        match=r"no answer from joint 2 \(id 2\) to a ping after 3 "
        r"tries: no status packet \(timeout\) \(joints 1..1 answered\)",
    ):
        DynamixelDriver(cell, bus.port, clock=clock).connect()
    bus.sync()
    assert sum(1 for i in bus.log if i.instruction == PING and i.sid == 2) == 3


def test_garbled_answers_at_connect_give_up_after_the_retries(
    cell: Cell, bus: Bus, clock: ManualClock
) -> None:
    bus.servos[1].garble = GARBLE_ALWAYS
    with pytest.raises(
        DriverError,
        match=r"joint 1 \(id 1\) to a ping after 3 tries: a garbled "
        r"status packet",
    ):
        DynamixelDriver(cell, bus.port, clock=clock).connect()


def test_eeprom_settings_are_not_forced_on_a_servo_with_torque_on(
    cell: Cell, driver: DynamixelDriver, bus: Bus, clock: ManualClock
) -> None:
    driver.hold()
    driver.close()  # the servos keep holding
    narrow = calibrated(cell)
    with pytest.raises(
        DriverError,
        match=r"joint 1 \(id 1\) has its torque on and its "
        r"max_position_limit, min_position_limit differ.*torque off",
    ):
        DynamixelDriver(narrow, bus.port, clock=clock).connect()
    assert bus.servos[1].get(48, 4) == 4040  # untouched


def test_bad_driver_settings_are_refused_before_any_port_is_opened(cell: Cell) -> None:
    nobody = dataclasses.replace(cell, driver=dataclasses.replace(cell.driver, ids=()))
    with pytest.raises(DriverError, match=r"needs 4 servo ids and models; the cell names ids"):
        DynamixelDriver(nobody, "/nonexistent")
    geared = dataclasses.replace(
        cell, driver=dataclasses.replace(cell.driver, gear=(1.0, 2.0, 1.0, 1.0))
    )
    with pytest.raises(DriverError, match=r"joint 2's limits -175..175° map to ticks -1935..6031"):
        DynamixelDriver(geared, "/nonexistent")
    with pytest.raises(InputError, match=r"retries = 0"):
        DynamixelDriver(cell, "/nonexistent", retries=0)
    with pytest.raises(DriverError, match=r"baud = 4500000 is not a speed the dynamixel-sdk"):
        DynamixelDriver(cell, "/nonexistent", baud=4_500_000).connect()


def test_a_missing_sdk_says_how_to_install_it(cell: Cell, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "dynamixel_sdk", None)  # `import dynamixel_sdk` fails
    with pytest.raises(DriverError, match=r"pip install 'conebot\[robot\]'"):
        DynamixelDriver(cell, "never-opened").connect()


# -- streaming -----------------------------------------------------------------------------


@pytest.mark.parametrize("calibration", ["shipped", "offsets, directions, gears"])
def test_a_whole_order_streamed_sends_the_plans_ticks(
    cell: Cell, plan: Plan, calibration: str, clock: ManualClock
) -> None:
    drive = cell if calibration == "shipped" else calibrated(cell)
    step = 1 / drive.driver.rate_hz  # every cycle of the 100 Hz stream (5 apart would jump)
    times = np.arange(0.0, plan.cycle_time_s, step)
    q, qd, _, _ = plan.evaluate(times)
    resolution = np.pi / 4096 / np.array(drive.driver.gear)  # half a tick, in joint radians
    home = dict(zip(IDS, expected_ticks(q[0], drive), strict=True))  # the arm stands at home
    with (
        Bus(IDS, COMPACT_MODELS, clock=clock.now, positions=home) as b,
        DynamixelDriver(drive, b.port, clock=clock) as d,
    ):
        d.hold()
        start = len(b.goal_writes())
        worst, last = np.zeros(4), d.read().q
        for qk, qdk in zip(q, qd, strict=True):  # a cycle: read, then write
            b.sync()  # the bus has heard the last sync write (it sends no status)
            clock.advance(step)
            state = d.read()
            assert state.faults == ()
            worst = np.maximum(worst, np.abs(state.q - last))  # where the last command put it
            d.command(qk, qdk)
            last = qk
        b.sync()
        sent = b.goal_writes()[start:]
    assert len(sent) == len(times)
    assert all(list(g) == IDS for g in sent)  # one sync write per cycle, every servo in it
    assert [list(g.values()) for g in sent] == [expected_ticks(qk, drive) for qk in q]
    assert np.all(worst <= resolution * (1 + 1e-9))  # read back to the tick


def test_velocity_and_effort_are_converted_with_units_direction_and_gear(
    cell: Cell, clock: ManualClock
) -> None:
    drive = calibrated(cell)
    with (
        Bus(IDS, COMPACT_MODELS, clock=clock.now) as b,
        DynamixelDriver(drive, b.port, clock=clock) as d,
    ):
        d.hold()
        s = b.servos[1]
        s.current_units = 100
        s.put(126, 2, 100)
        s.put(128, 4, -50)  # present velocity, 0.229 rpm units
        state = d.read()
    rad_s = -50 * 0.229 * 2 * math.pi / 60  # at the motor
    assert state.qd[0] == pytest.approx(-rad_s / 1.25)  # direction −1, gear 1.25
    nm = 100 * 2.69e-3 * 10.6 / 4.4  # XM540-W270: stall torque / stall current
    assert state.effort[0] == pytest.approx(-nm * 1.25)


# -- faults --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("bit", "kind", "shutdown"),
    [
        (0, "input voltage", False),
        (2, "overheating", True),
        (3, "encoder", False),
        (4, "electrical", True),
        (5, "overload", True),
    ],
)
def test_a_hardware_error_bit_is_a_joint_fault(
    driver: DynamixelDriver, bus: Bus, bit: int, kind: str, shutdown: bool
) -> None:
    driver.hold()
    bus.servos[4].raise_error(1 << bit)
    state = driver.read()
    assert [(f.joint, f.kind) for f in state.faults] == [(4, kind)]
    assert state.torque_on is not shutdown  # Shutdown (63) = 0x34 turns the torque off
    assert bus.servos[4].torque is not shutdown


def test_reboot_clears_a_hardware_error(driver: DynamixelDriver, bus: Bus) -> None:
    driver.hold()
    bus.servos[2].raise_error(0x20)  # overload: torque off, torque on refused
    with pytest.raises(
        DriverError,
        match=r"joint 2 \(id 2\) refused torque_enable \(64\) = 1: "
        r"result fail \(the servo reports a hardware error\)",
    ):
        driver.hold()
    driver.reboot(2)
    assert bus.servos[2].get(70, 1) == 0 and bus.servos[2].get(98, 1) == 5  # watchdog re-armed
    assert driver.read().faults == () and not driver.torque_on
    driver.hold()
    assert all(s.torque for s in bus.servos.values())


def test_a_persistent_error_survives_a_reboot(driver: DynamixelDriver, bus: Bus) -> None:
    bus.servos[3].raise_error(0x04, persistent=True)  # still too hot
    driver.reboot()
    assert [(f.joint, f.kind) for f in driver.read().faults] == [(3, "overheating")]


def test_a_servo_that_stops_answering_is_lost_feedback_then_a_driver_error(
    driver: DynamixelDriver, bus: Bus, clock: ManualClock
) -> None:
    driver.hold()
    driver.command(np.array([0.01, 0.02, 0.03, 0.04]), np.zeros(4))
    known = driver.read().q
    bus.servos[3].silent = True
    reads = sum(1 for i in bus.log if i.instruction == READ and i.sid == 3)
    clock.advance(0.01)
    state = driver.read()
    assert [(f.joint, f.kind) for f in state.faults] == [(3, "lost feedback")]
    assert "id 3: no status packet" in state.faults[0].detail
    assert state.q[2] == known[2] and state.qd[2] == 0.0  # its last known angle
    bus.sync()
    assert sum(1 for i in bus.log if i.instruction == READ and i.sid == 3) == reads + 1
    with pytest.raises(
        DriverError,
        match=r"cannot hold without the present positions: joint 3 "
        r"\(id 3\)",
    ):
        driver.hold()


def test_one_garbled_status_is_read_again_and_not_reported(
    driver: DynamixelDriver, bus: Bus
) -> None:
    bus.servos[2].garble = 1
    state = driver.read()
    assert state.faults == ()
    assert [i.instruction for i in bus.log[-2:]] == [SYNC_READ, READ]
    assert bus.log[-1].sid == 2


def test_garbled_status_every_time_is_lost_feedback(driver: DynamixelDriver, bus: Bus) -> None:
    bus.servos[2].garble = GARBLE_ALWAYS
    state = driver.read()
    assert [(f.joint, f.kind) for f in state.faults] == [(2, "lost feedback")]
    assert "garbled status packet" in state.faults[0].detail


# -- the watchdog --------------------------------------------------------------------------


def test_the_watchdog_holds_the_servos_when_the_host_stops_talking(
    cell: Cell, clock: ManualClock
) -> None:
    with (
        Bus(IDS, COMPACT_MODELS, clock=clock.now, lag_s=0.2) as b,
        DynamixelDriver(cell, b.port, clock=clock) as d,
    ):
        d.hold()
        goal = np.array([0.5, -0.4, 0.3, -0.2])
        for k in range(1, 11):  # set points that never jump (the driver refuses a jump)
            d.command(goal * k / 10, np.zeros(4))
        b.sync()
        clock.advance(0.09)  # under the 0.1 s watchdog: still armed, still moving
        b.tick()
        assert not any(s.watchdog_expired for s in b.servos.values())
        clock.advance(0.2)  # the host stays silent past it
        b.tick()
        assert all(s.watchdog_expired for s in b.servos.values())
        held = [s.position for s in b.servos.values()]
        way = [
            (p - 2048) / (g - 2048) for p, g in zip(held, expected_ticks(goal, cell), strict=True)
        ]
        assert all(0.2 < w < 0.6 for w in way)  # stopped short of the goal: 1 − e^(−0.1/0.2)
        clock.advance(1.0)
        b.tick()
        assert [s.position for s in b.servos.values()] == held  # it stays where it stopped
        state = d.read()
        assert [(f.joint, f.kind) for f in state.faults] == [(j, "watchdog") for j in (1, 2, 3, 4)]
        d.command(goal, np.zeros(4))  # goal writes are refused while it stands
        b.sync()
        assert b.log[-1].refused == dict.fromkeys(IDS, ERR_ACCESS)
        d.hold()  # clears it and holds where the arm is
        assert not any(s.watchdog_expired for s in b.servos.values())
        assert [s.get(116, 4) for s in b.servos.values()] == [round(p) for p in held]
        assert d.read().faults == ()
        d.command(d.read().q, np.zeros(4))  # from where it holds: accepted again
        b.sync()
        assert b.log[-1].refused == {}
