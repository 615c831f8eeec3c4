"""Long fuzz run of every hal parser and driver (the suite's tests/fuzz runs a few hundred).

    python benchmarks/fuzz.py [--frames N] [--seed S] [--json PATH|-]

For each parser (NMEA, XBus, SBUS, Maestro decoder) N frames (default 10^6) with good
framing and checksums and hostile fields (tests/fuzz/frames.py) go through the parser and,
in batches, through the driver's reader over a byte pipe.  Counted: frames parsed, frames
refused with the documented error, values refused by the driver, and what must stay 0:
an exception other than the documented one escaping a parser, any exception escaping a
driver, and an invalid value (``valid`` False) returned by a driver.  Exit status 1 if one
of those is not 0.  Also printed: frames per second of each parser.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from hal.maestro import MaestroDecoder, MaestroParseError, PulseLimits, parse_set_target  # noqa: E402
from hal.nmea import NmeaCompass, NmeaGps, NmeaParseError, parse_nmea  # noqa: E402
from hal.sbus import US_OF_COUNT, SbusParseError, SbusRcInput, parse_sbus  # noqa: E402
from hal.serialio import pipe_pair  # noqa: E402
from hal.xsens import XbusParseError, XsensImuGps, parse_xbus  # noqa: E402
from tests.fuzz import frames  # noqa: E402

BATCH = 200            # frames handed to a driver per poll


class Clock:
    def __init__(self) -> None:
        self.t_s = 0.0

    def now(self) -> float:
        return self.t_s


def _valid(value) -> bool:
    valid = getattr(value, "valid", None)
    if valid is not None:
        return valid
    channels = getattr(value, "channels", None)            # RcFrame: pulses [us]
    if channels is not None:
        return len(channels) == 16 and all(US_OF_COUNT[0] <= c <= US_OF_COUNT[-1] for c in channels)
    return 0 <= value.channel <= 23 and 0.0 <= PulseLimits().command(value.pulse_us) <= 1.0


def fuzz(name, make, parse, error, drivers, n: int, seed: int) -> dict:
    rng = random.Random(seed)
    counts = {"frames": n, "parsed": 0, "refused_by_parser": 0, "refused_values": 0,
              "escaped_parser": 0, "escaped_driver": 0, "invalid_returned": 0}
    clock = Clock()
    ends = []
    for driver_class in drivers:
        host, dev = pipe_pair()
        ends.append((driver_class(host, clock) if driver_class is not MaestroDecoder
                     else MaestroDecoder(host), dev))
    batch = []
    wall0 = time.perf_counter()
    for k in range(n):
        data = make(rng)
        try:
            parse(data)
            counts["parsed"] += 1
        except error:
            counts["refused_by_parser"] += 1
        except Exception:                                  # noqa: BLE001 (what we count)
            counts["escaped_parser"] += 1
        batch.append(data)
        if len(batch) == BATCH or k == n - 1:
            clock.t_s += 0.02
            blob = b"".join(batch)
            batch.clear()
            for driver, dev in ends:
                dev.write(blob)
                try:
                    out = driver.poll()
                except Exception:                          # noqa: BLE001 (what we count)
                    counts["escaped_driver"] += 1
                    continue
                values = out[0] + out[1] if isinstance(out, tuple) else out
                # (key, value) pairs carry the value second; a measurement is a named tuple itself
                values = [v[1] if isinstance(v, tuple) and not hasattr(v, "_fields") else v for v in values]
                counts["invalid_returned"] += sum(not _valid(v) for v in values)
    counts["refused_values"] = sum(getattr(d, "stats", None).samples_rejected for d, _ in ends
                                   if getattr(d, "stats", None) is not None)
    counts["frames_per_s"] = round(n / (time.perf_counter() - wall0))
    print(f"{name:8} " + " ".join(f"{key}={value}" for key, value in counts.items()), flush=True)
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1_000_000, help="frames per parser")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="PATH|-", help="write the counts as JSON here")
    args = parser.parse_args(argv)
    if args.frames < 1:
        parser.error("--frames must be at least 1")
    results = {
        "nmea": fuzz("nmea", frames.nmea_sentence, parse_nmea, NmeaParseError,
                     (NmeaCompass, NmeaGps), args.frames, args.seed),
        "xbus": fuzz("xbus", frames.xbus_frame, parse_xbus, XbusParseError, (XsensImuGps,),
                     args.frames, args.seed),
        "sbus": fuzz("sbus", frames.sbus_frame, parse_sbus, SbusParseError, (SbusRcInput,),
                     args.frames, args.seed),
        "maestro": fuzz("maestro", frames.maestro_command, parse_set_target, MaestroParseError,
                        (MaestroDecoder,), args.frames, args.seed),
    }
    if args.json == "-":
        json.dump(results, sys.stdout, indent=2)
        print()
    elif args.json:
        with open(args.json, "w") as stream:
            json.dump(results, stream, indent=2)
    bad = sum(r[key] for r in results.values()
              for key in ("escaped_parser", "escaped_driver", "invalid_returned"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
