"""The generated page of a benchmark: its printed report, under the commit and machine that produced it.

    with benchmark_page("core", __doc__):
        main()          # everything printed inside also goes to docs/benchmarks/core.md

The page holds the provenance line, the load average at the start and at the end (other processes inflate
the times), the benchmark's description (its docstring's first paragraph) and the printed report verbatim.
``--no-page`` on a benchmark's command line (removed before its own parser sees it) prints only.
"""
import contextlib
import io
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ancf_studies.provenance import provenance_markdown  # noqa: E402

PAGES = ROOT / "docs" / "benchmarks"


class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self.streams = streams

    def write(self, text):
        for stream in self.streams:
            stream.write(text)
        return len(text)

    def flush(self):
        for stream in self.streams:
            stream.flush()


@contextlib.contextmanager
def benchmark_page(name, doc):
    """Run the block with stdout also captured; on success write ``docs/benchmarks/<name>.md``."""
    if "--no-page" in sys.argv:
        sys.argv.remove("--no-page")
        yield None
        return
    command = " ".join(["python", os.path.relpath(sys.argv[0], ROOT)] + sys.argv[1:])
    header = provenance_markdown(command)
    load0 = os.getloadavg()[0]
    captured = io.StringIO()
    with contextlib.redirect_stdout(_Tee(sys.stdout, captured)):
        yield captured
    load1 = os.getloadavg()[0]
    summary = doc.strip().split("\n\n")[0]
    PAGES.mkdir(parents=True, exist_ok=True)
    path = PAGES / f"{name}.md"
    path.write_text(f"# Benchmark: {name}\n\n{header}\n\n> Load average at the start {load0:.2f}, at the end "
                    f"{load1:.2f}, on {os.cpu_count()} cores.\n\n{summary}\n\n```\n{captured.getvalue().rstrip()}\n```\n")
    print(f"wrote {os.path.relpath(path, ROOT)}", file=sys.stderr)
