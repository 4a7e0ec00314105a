#!/usr/bin/env python
"""Build the FMUs of fmu_src/ (FMI 2.0 co-simulation) into dist/.

    python build_fmu.py                      # dist/SliderCrank.fmu, SpinUp.fmu, SpeedController.fmu,
                                             # the cross-check files and the SSP
    python build_fmu.py --fmu SpinUp --set SpinUp.case=wu --dest out
    python build_fmu.py --help

The command line only: the build is fmu_src/packaging/, and what it builds is what each slave in fmu_src/
declares (fmu_src.SLAVES). Nothing imports this script.
"""
import argparse
import sys
from pathlib import Path

from fmu_src.packaging.build import DIST, RUNTIMES, build
from fmu_src.packaging.slaves import FMUS, parse_sets
from fmu_src.packaging.sources import LIBRARY, LIBRARY_DIR

EPILOG = """examples:
  python build_fmu.py
  python build_fmu.py --fmu SliderCrank --set SliderCrank.model=C --set SliderCrank.h_max=5e-4
  python build_fmu.py --fmu SpinUp --set SpinUp.case=wu --no-cross-check --dest /tmp/fmus
Start-value overrides change the defaults written into modelDescription.xml, and the prebuilt model
(resources/plan.bin) with them; every parameter can still be set by the importing tool."""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Build dist/SliderCrank.fmu, dist/SpinUp.fmu and dist/SpeedController.fmu (FMI 2.0 "
                    "co-simulation) and their FMI Cross-Check files (<Name>_in.csv, _ref.csv, _ref.opt).",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    p.add_argument("--fmu", action="append", choices=list(FMUS), dest="fmus",
                   help="FMU to build (repeatable; default: all)")
    p.add_argument("--dest", default=str(DIST), help="destination directory (default: dist/)")
    p.add_argument("--set", action="append", default=[], metavar="FMU.VAR=VALUE",
                   help="override the default (start value) of a parameter or input, e.g. "
                        "SliderCrank.model=C, SpinUp.case=wu, SpinUp.drive=torque (repeatable)")
    p.add_argument("--library", default=str(LIBRARY_DIR),
                   help=f"path of the {LIBRARY} package to bundle (default: ./{LIBRARY})")
    p.add_argument("--runtime", choices=RUNTIMES, default="auto",
                   help="self-contained (the FMU carries its builder, frozen with PyInstaller: parameters other "
                        "than the start values need no Python on the host), host (the light flavour: they are "
                        "built by the host's python3 with numpy), or auto (default: self-contained when "
                        "PyInstaller is installed, else host). Both step natively.")
    p.add_argument("--native-object", default=None, metavar="PATH",
                   help="a compiled object of the library's native entries to link (default: compile them "
                        "ahead of time)")
    p.add_argument("--no-cross-check", action="store_true",
                   help="do not write the _in.csv/_ref.csv/_ref.opt files")
    p.add_argument("--ref-stop-time", type=float, default=None,
                   help="stop time of the cross-check reference (default: the DefaultExperiment's)")
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        build(args.fmus or list(FMUS), Path(args.dest), Path(args.library), parse_sets(args.set),
              cross_check=not args.no_cross_check, ref_stop_time=args.ref_stop_time, runtime=args.runtime,
              native=Path(args.native_object) if args.native_object else None)
    except RuntimeError as exc:
        print(exc, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
