"""The ``compile`` rows of ``benchmarks/run.py`` as the Markdown table of docs/architecture.md.

::

    .venv/bin/python benchmarks/run.py --only compile > compile.jsonl
    .venv/bin/python benchmarks/compile_table.py compile.jsonl

prints one line per family (family, cold s, cold CPU s, warm s, specialisations) and the
total, in the order of the table in "Compile time", plus the commit and load the rows were
measured at; paste the numbers into the table's next column pair.
"""

from __future__ import annotations

import json
import sys


def table(lines: list[str]) -> str:
    """Markdown rows of the compile table from the JSON lines of ``run.py --only compile``."""
    rows = [json.loads(x) for x in lines if x.startswith("{")]
    rows = [r for r in rows if r.get("name") == "compile"]
    out = ["| family | cold s | cold CPU s | warm s | specialisations |",
           "| --- | ---: | ---: | ---: | ---: |"]
    for r in rows:
        name = f"**{r['family']}**" if r["family"] == "total" else f"`{r['family']}`"
        out.append(f"| {name} | {r['cold_s']:.1f} | {r['cold_cpu_s']:.1f} | {r['warm_s']:.2f} | "
                   f"{r['specialisations']} |")
    total = next((r for r in rows if r["family"] == "total"), None)
    if total is not None:
        out.append("")
        out.append(f"commit {total['commit']}, {total['threads']} cores, 1-min load average "
                   f"{total['load_avg_1min']['cold'][0]:.1f}-{total['load_avg_1min']['cold'][1]:.1f} "
                   f"(cold) and {total['load_avg_1min']['warm'][0]:.1f}-"
                   f"{total['load_avg_1min']['warm'][1]:.1f} (warm); processes "
                   f"{total['process_s']['cold']:.0f} s and {total['process_s']['warm']:.0f} s, "
                   f"imports {total['import_s']['cold']:.1f} s and {total['import_s']['warm']:.1f} s")
    return "\n".join(out)


def main(argv: list[str]) -> int:
    if len(argv) > 1:
        print("usage: compile_table.py [compile.jsonl]  (default: stdin)", file=sys.stderr)
        return 2
    if argv:
        with open(argv[0]) as fh:
            lines = fh.read().splitlines()
    else:
        lines = sys.stdin.read().splitlines()
    print(table(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
