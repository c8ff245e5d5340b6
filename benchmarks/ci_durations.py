"""Two CI runs side by side: the slowest tests and files of the first, and what they take in the second.

Usage::

    python -m pytest -q -n 2 --junitxml=before.xml      # on a fresh clone, idle machine
    python -m pytest -q -n 2 --junitxml=after.xml
    python benchmarks/ci_durations.py before.xml after.xml [--top 10] [--label-before X --label-after Y]

Per test: setup + call + teardown as the junit report gives it (``--dist loadfile``: a module
fixture's time lands on the first test of its file). Prints Markdown: the totals, the ``--top``
slowest tests of the first run with their time in the second, and the same per file.
"""

from __future__ import annotations

import argparse
import collections
import xml.etree.ElementTree as ET


def per_test(path: str) -> dict[str, float]:
    out: dict[str, float] = collections.defaultdict(float)
    for tc in ET.parse(path).iter("testcase"):
        out[f"{tc.get('classname')}::{tc.get('name')}"] += float(tc.get("time") or 0.0)
    return dict(out)


def per_file(tests: dict[str, float]) -> dict[str, float]:
    out: dict[str, float] = collections.defaultdict(float)
    for name, t in tests.items():
        out[name.split("::")[0].replace(".", "/") + ".py"] += t
    return dict(out)


def table(title: str, before: dict[str, float], after: dict[str, float], top: int, a: str, b: str) -> list[str]:
    rows = sorted(before.items(), key=lambda kv: -kv[1])[:top]
    lines = [f"### {title}", "", f"| {a} s | {b} s | ratio | name |", "|---:|---:|---:|---|"]
    for name, t in rows:
        u = after.get(name)
        lines.append(f"| {t:.1f} | {'' if u is None else f'{u:.1f}'} | {'' if not u else f'{u / t:.2f}'} | `{name}` |")
    return lines + [""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--label-before", default="before")
    ap.add_argument("--label-after", default="after")
    args = ap.parse_args()
    t0, t1 = per_test(args.before), per_test(args.after)
    a, b = args.label_before, args.label_after
    out = [
        f"- sum of test times: {a} {sum(t0.values()):.0f} s ({len(t0)} tests), "
        f"{b} {sum(t1.values()):.0f} s ({len(t1)} tests); ratio {sum(t1.values()) / sum(t0.values()):.2f}",
        "",
    ]
    out += table(f"The {args.top} slowest tests of {a}", t0, t1, args.top, a, b)
    out += table(f"The {args.top} slowest files of {a}", per_file(t0), per_file(t1), args.top, a, b)
    print("\n".join(out))


if __name__ == "__main__":
    main()
