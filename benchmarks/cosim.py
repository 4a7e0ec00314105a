"""The co-simulated speed loops' wall time: 10 s of the default loop per master (ours, fmpy's SSP runner,
libcosim) against the monolithic run, in one process (the ``bench`` part of the studies' co-simulation
report, which writes docs/figures/cosim_results_bench.md).

    python benchmarks/cosim.py                 # = python -m ancf_studies cosim-report --only bench
    python benchmarks/cosim.py --only map      # any part of the report (see ancf_studies.cosim.report)
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ancf_studies.__main__ import main  # noqa: E402

if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(["cosim-report"] + (args if "--only" in args else ["--only", "bench"] + args)))
