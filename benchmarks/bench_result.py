"""Reading a result file (``read_result``) against the plain way to read it: ``json.load``.

Two files are written once: a long sweep of 100 000 load cases, 5 parts of 4 marks and 7 joints,
every per-load-case array inline in the JSON (``sidecar=False``), and the 7-joint, 9-load-case
identification of the pseudo-McPherson example (``tests/support/result_examples.py``). On each,
in the same process, the median time of ``read_result`` (parse, check against the JSON Schema,
decode into a ``Result``) against ``json.load`` of the same file, the floor any reader pays. The
aim: the checks and the decoding cost at most as much again as the parsing (2x ``json.load``).

    python benchmarks/bench_result.py [--repeat N] [--load-cases N]

(When this benchmark was written, the reader that walks the schema was also measured against the
hand-written rules it replaced: 0.60x their time on the long file, 0.66x on the small one.)
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from common import ROOT, Line, median_time

LOAD_CASES = 100_000
AIM = 2.0


def write_files(folder: Path, n_load_cases: int) -> dict[str, Path]:
    """The two result files, written by this tree's writer."""
    sys.path.insert(0, str(ROOT / "tests" / "support"))
    from hardpoints.io.result import write_result_json

    import result_examples as examples

    files = {
        f"{n_load_cases:,} load cases, inline": folder / "long.json",
        "7 joints, 9 load cases": folder / "corner.json",
    }
    long, corner = files.values()
    write_result_json(examples.long_sweep(n_load_cases), long, sidecar=False)
    write_result_json(examples.identified(monte_carlo=True), corner)
    return files


def run(repeat: int, n_load_cases: int = LOAD_CASES) -> list[Line]:
    from hardpoints.io.result import read_result

    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        files = write_files(Path(tmp), n_load_cases)
        print(f"Result file: read_result against json.load (median of {repeat} calls, same process)")
        for name, path in files.items():
            ours = median_time(lambda path=path: read_result(path), repeat)
            plain = median_time(lambda path=path: json.loads(path.read_bytes()), repeat)
            figures = f"read_result {ours * 1e3:9.2f} ms   json.load {plain * 1e3:9.2f} ms"
            print(f"  {name:<28} {figures}   {ours / plain:.2f}x")
            lines.append(
                Line(
                    f"read_result, {name}",
                    f"{ours * 1e3:.2f} ms",
                    f"json.load: {plain * 1e3:.2f} ms",
                    f"{ours / plain:.2f}x",
                    f"<= {AIM}x",
                    ours / plain <= AIM,
                )
            )
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed calls (median)")
    parser.add_argument("--load-cases", type=int, default=LOAD_CASES, help="load cases of the long file")
    args = parser.parse_args(argv)
    for line in run(args.repeat, args.load_cases):
        print(f"{line.name}: {line.figure}; {line.against}; {line.ratio}; aim {line.aim}: {line.met}")


if __name__ == "__main__":
    main()
