"""``usv-autopilot --config FILE``: the autopilot on the vehicle (started by systemd).

Exit status 2 with one line on standard error for a bad configuration or parameter file, or
a directory, signing key or endpoint it names that cannot be used (all found by ``--check``,
before any device is opened); 1 if a device cannot be opened or configured.  SIGTERM/SIGINT
stop the loop cleanly (motors off, log flushed, parameters saved).
"""
from __future__ import annotations

import argparse
import signal
import sys
import time

import serial

from apps.stack import Stack, build_params, build_stack
from autopilot.config import AutopilotConfig, SerialPort, check_paths, load_config
from autopilot.control.base import Controller
from autopilot.core import build_controller
from autopilot.errors import ConfigError
from autopilot.params import ParamRegistry
from ground import link as ground_link
from hal.interfaces import HalBundle
from hal.realtime import MonotonicClock


def build_vehicle_hal(config: AutopilotConfig) -> HalBundle:
    """Serial backends of the [sensors] section; absent devices get null backends.

    Every port must open now (else OSError: exit 1).  Later, a USB adapter that vanishes
    is reopened with backoff by its stable ``/dev/serial/by-id`` name when udev gave it
    one, else by the configured path (``hal.serialio.ReconnectingPort``)."""
    from hal import null
    from hal.maestro import MaestroMotorOutput
    from hal.nmea import NmeaCompass, NmeaGps
    from hal.sbus import SbusRcInput
    from hal.serialio import ReconnectingPort, open_serial_port, stable_name
    from hal.xsens import XsensImuGps

    s = config.sensors
    clock = MonotonicClock()

    def port(spec: SerialPort, **kwargs) -> ReconnectingPort:
        device = stable_name(spec.port)
        return ReconnectingPort(lambda: open_serial_port(device, spec.baud, **kwargs), clock,
                                spec.port, port=open_serial_port(spec.port, spec.baud, **kwargs))

    imu_gps = XsensImuGps(port(s.xsens), clock)
    imu_gps.configure()
    return HalBundle(
        clock=clock,
        imu_gps=imu_gps,
        compass=NmeaCompass(port(s.compass), clock) if s.compass else null.NullCompass(),
        motors=MaestroMotorOutput(port(s.maestro), **s.maestro.options),
        rc=(SbusRcInput(port(s.sbus, parity=serial.PARITY_EVEN, stopbits=serial.STOPBITS_TWO), clock)
            if s.sbus else null.NullRcInput()),
        gps=NmeaGps(port(s.gps), clock) if s.gps else None,
    )


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="usv-autopilot", description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, help="vehicle configuration (TOML)")
    parser.add_argument("--check", action="store_true",
                        help="validate the configuration and parameters, then exit")
    return parser


def check_config(config: AutopilotConfig) -> tuple[ParamRegistry, Controller]:
    """Everything the configuration names, checked before any device is opened: the
    controller, the parameters, the log, parameter and tlog directories, the MAVLink
    endpoints and signing key (ConfigError: exit 2, never restarted by systemd)."""
    if config.sensors.sitl:
        raise ConfigError(f'{config.path}: sensors = "sitl": use usv-sitl for the simulator')
    controller = build_controller(config)
    check_paths(config)
    ground_link.check_config(config)
    return build_params(config, controller), controller


def build_vehicle_stack(config: AutopilotConfig, params: ParamRegistry,
                        controller: Controller) -> Stack:
    """The vehicle stack: serial HAL on the monotonic clock, stall guard thread on."""
    stack = build_stack(config, build_vehicle_hal(config), params=params, controller=controller,
                        cost_timer=time.perf_counter, stall_guard=True)
    ground_link.attach(stack)          # the [mavlink] endpoints
    return stack


def run_stack(stack: Stack) -> None:
    """Run until SIGTERM/SIGINT, then close cleanly."""
    def stop(_signum, _frame):
        stack.loop.stop()
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    try:
        stack.run()
    finally:
        stack.close()


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        config = load_config(args.config)
        params, controller = check_config(config)
        if args.check:
            print(f"{args.config}: OK")
            return 0
        stack = build_vehicle_stack(config, params, controller)
    except ConfigError as exc:
        print(f"usv-autopilot: {exc}", file=sys.stderr)
        return 2
    except (OSError, TimeoutError, RuntimeError) as exc:
        print(f"usv-autopilot: cannot start the hardware: {exc}", file=sys.stderr)
        return 1
    run_stack(stack)
    return 0


if __name__ == "__main__":
    sys.exit(main())
