"""Read the valgrind logs of a conformance run by their frames (not part of the test suite: too slow).

    PYTHONMALLOC=malloc PYTHONPATH=tests valgrind --error-exitcode=99 --log-file=LOGS/vg.%p.log \\
        .venv/bin/python -m conformance JOB.json RESULTS.json
    PYTHONPATH=tests .venv/bin/python -m conformance.valgrind LOGS RESULTS.json

CPython itself gives valgrind reports in every process (uninitialised values
from the random module's seeding), and a child inherits its parent's count,
so every child exits with 99: what matters are the errors with a frame in an
FMU's binary or in pythonfmu's.  They are listed by case (the runner records
each child's pid); the others are only counted.
"""

import json
import re
import sys
from collections import Counter
from pathlib import Path

HEADS = re.compile(r"^(Invalid (read|write|free)|Conditional jump|Use of uninitialised|Syscall param|Mismatched free|"
                   r"Source and destination overlap|Argument .* of function)")


def errors(log):
    """(first line, frames) of each error in a valgrind log."""
    for block in re.split(r"\n==\d+== \n", log.read_text(errors="replace")):
        lines = [re.sub(r"^==\d+== ?", "", line) for line in block.splitlines()]
        head = next((line for line in lines if HEADS.match(line)), None)
        if head is not None:
            yield head, lines


def main(logs, results):
    outcomes = json.loads(Path(results).read_text())
    cases = {t["pid"]: t["name"] for t in outcomes["tasks"] + outcomes["reruns"]}
    in_fmus, elsewhere = [], Counter()
    for log in sorted(Path(logs).glob("vg.*.log")):
        pid = int(log.stem.split(".")[1])
        for head, lines in errors(log):
            frames = [line.strip() for line in lines if "/binaries/" in line or "pythonfmu" in line]
            if frames:
                in_fmus.append((cases.get(pid, f"the runner (pid {pid})"), head, frames[:3]))
            else:
                elsewhere[head.split(" (")[0]] += 1
    print(f"{len(in_fmus)} errors with a frame in an FMU's or pythonfmu's binary")
    for case, head, frames in in_fmus:
        print(f"  {case}: {head}\n    " + "\n    ".join(frames))
    print(f"{sum(elsewhere.values())} others (CPython, ld.so, libffi):")
    for head, count in elsewhere.most_common(8):
        print(f"  {count:5d} {head}")
    return 1 if in_fmus else 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:3]))
