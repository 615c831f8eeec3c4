"""Compile the tick's modules with mypyc, in place (optional packaging: the same source, the same numbers).

    python3 -m pip install -e '.[native]'     # mypy, which carries mypyc
    python3 deploy/build_native.py            # build (a minute or two); needs gcc and the Python headers
    python3 deploy/build_native.py --clean    # remove the compiled modules: pure Python again

mypyc (part of mypy) compiles type-annotated Python to C extension modules from the same
``.py`` files, which stay the code that is read, reviewed and tested: nothing in them is
written for the compiler.  The compiled modules (``NATIVE_MODULES``) are the tick's path: the
byte protocols and drivers, the SITL HAL and its sensor models, the loop, the autopilot core,
failsafes and status, the EKF around filterpy, the controllers, and the trial layer's stack
pilot.  They give the same numbers to the last bit (CI checks ``benchmarks/same_numbers.py``
against the pure build; docs/compiled-build.md says which tests to run on a built tree).
Everything else runs pure Python, as does a tree where this was never run.

Packaging.  Each ``X.py`` gets an extension module ``X.cpython-*.so`` beside it, which Python
loads in preference to the source; all of them load their code from one shared library,
``usv_native/compiled__mypyc*.so`` (``GROUP``).  The build records each source's SHA-256 in
``usv_native/build.json``; the ``usv_native`` package checks the record when it is imported,
which is the first thing any compiled module does, so a source edited since the build is
refused (with the command that fixes it) before any compiled code runs.

What is not compiled, and why (mypyc's rules, not the layout's):

* ``hal/interfaces.py`` and ``autopilot/control/base.py``: the contracts.  Interpreted classes
  derive from their abstract classes (the null backends, the vehicle's clock, test doubles), and
  an interpreted class cannot derive from a compiled one (the values the backends pass,
  ``hal/values.py``, are compiled);
* ``hal/errors.py``: mypyc compiles no class derived from OSError, TimeoutError or RuntimeError,
  so the drivers' errors are kept out of the compiled ``hal/serialio.py`` and ``hal/xsens.py``;
* ``hal/pty.py``: its ``CountingSerial`` derives from pyserial's ``Serial``, whose layout mypyc
  cannot know (the pseudo-terminal transport is the SITL's opt-in one, off the default path);
* ``autopilot/estimation/covariance.py``: a subclass of filterpy's untyped EKF, kept out of the
  compiled ``ekf.py``.

Compiled modules must type-check clean under the ``[mypy]`` settings of setup.cfg (mypyc
refuses them otherwise).  Compiled objects have no ``__dict__`` and cannot be deep-copied;
code that needs a controller's state back uses its ``snapshot()`` / ``restore()``.
"""
from __future__ import annotations

import argparse
import glob
import importlib.util
import json
import os
import shutil
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the guard loaded by path: importing the usv_native package would run its check, which refuses
# the stale build this script is about to replace
_spec = importlib.util.spec_from_file_location("_native_guard", os.path.join(ROOT, "usv_native", "__init__.py"))
guard = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(guard)

NATIVE_MODULES = (
    "hal/stats.py", "hal/values.py", "hal/serialio.py", "hal/xsens.py", "hal/maestro.py", "hal/sbus.py", "hal/nmea.py",
    "hal/geodesy.py", "hal/sitl.py", "hal/sitl_sensors.py",
    "autopilot/loop.py", "autopilot/core.py", "autopilot/failsafe.py", "autopilot/status.py",
    "autopilot/inputs.py", "autopilot/rc.py", "autopilot/fence_monitor.py", "autopilot/reporting.py",
    "autopilot/speed_limit.py", "autopilot/arming.py", "autopilot/aux_outputs.py",
    "autopilot/battery.py", "autopilot/battery_monitor.py", "autopilot/thrust_scaling.py",
    "autopilot/accel_offsets.py", "autopilot/accel_calibration.py",
    "autopilot/modes/base.py", "autopilot/modes/manual.py", "autopilot/modes/hold.py",
    "autopilot/modes/loiter.py", "autopilot/modes/auto.py", "autopilot/modes/rtl.py",
    "autopilot/modes/guided.py", "autopilot/modes/test.py", "autopilot/modes/smart_rtl.py",
    "autopilot/navigation/breadcrumbs.py",
    "autopilot/estimation/ekf.py", "autopilot/estimation/estimator.py", "apps/sitl_estimator.py",
    "autopilot/control/signals.py", "autopilot/control/model.py", "autopilot/control/allocation.py",
    "autopilot/control/observer.py", "autopilot/control/lag.py", "autopilot/control/dobs.py",
    "autopilot/control/backstepping.py", "autopilot/control/adaptive.py", "autopilot/control/pid.py",
    "autopilot/control/validation.py",
    "trials/stack.py",
)
PLAIN = ("hal/interfaces.py", "autopilot/control/base.py", "hal/errors.py", "hal/pty.py",
         "autopilot/estimation/covariance.py")       # never compiled (the docstring says why)
PACKAGES = ("apps", "autopilot", "ground", "hal", "sim", "sysid", "trials", "usv_native", "vessel")
GROUP = "usv_native.compiled"   # the shared library every compiled module loads
BUILD_DIR = os.path.join(ROOT, "build", "native")


def compiled_files() -> list[str]:
    """Every extension module in the project's packages (it has none but this build's, of this
    or an earlier module list)."""
    return sorted(path for package in PACKAGES
                  for path in glob.glob(os.path.join(ROOT, package, "**", "*.so"), recursive=True))


def clean() -> None:
    for path in compiled_files() + [guard.MANIFEST]:
        if os.path.exists(path):
            os.remove(path)
    shutil.rmtree(BUILD_DIR, ignore_errors=True)


def build() -> None:
    try:
        from mypyc.build import mypycify
    except ImportError:
        sys.exit("mypyc is not installed: python3 -m pip install -e '.[native]'")
    from setuptools import setup

    clean()           # a half-built tree never runs: first back to pure Python
    os.chdir(ROOT)
    setup(name="usv-autopilot-native", script_args=[
              "build_ext", "--inplace", "--build-temp", os.path.join(BUILD_DIR, "temp"),
              "--build-lib", os.path.join(BUILD_DIR, "lib")],
          ext_modules=mypycify(list(NATIVE_MODULES), group_name=GROUP, target_dir=BUILD_DIR,
                               opt_level="3"))
    with open(guard.MANIFEST, "w", encoding="utf-8") as f:
        json.dump({"sources": {rel: guard.source_digest(os.path.join(ROOT, rel))
                               for rel in NATIVE_MODULES}},
                  f, indent=1, sort_keys=True)
    print(f"compiled {len(NATIVE_MODULES)} modules ({len(compiled_files())} extension files); "
          f"`python deploy/build_native.py --clean` undoes it")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clean", action="store_true", help="remove the compiled modules")
    args = parser.parse_args(argv)
    if args.clean:
        clean()
        print("compiled modules removed: pure Python")
    else:
        build()
    return 0


if __name__ == "__main__":
    sys.exit(main())
