#!/usr/bin/env bash
# The CEC'2013 niching suite as the competition runs it (docs/cec2013.md): F1-F20 at their full budgets,
# the paper's BMO, the niching variant and GSO, 25 runs each (seeds 0-24) on 2 processes; the table to
# docs/study/cec2013/table.txt and every run's counts to docs/study/cec2013/result.json.
# The short form CI runs is tests/test_cec2013.py (two functions, two runs, 5 % of the budgets).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=docs/study/cec2013
mkdir -p "$out"
runs=${RUNS:-25}
python -m bmo3d.bench.cec2013 --runs "$runs" --workers "${WORKERS:-2}" --json > "$out/result.json"
python - "$out/result.json" > "$out/table.txt" <<'PY'
import json, sys
from bmo3d.bench.cec2013 import format_table
print(format_table(json.load(open(sys.argv[1]))))
PY
cat "$out/table.txt"
