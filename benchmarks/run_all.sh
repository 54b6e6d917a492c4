#!/usr/bin/env bash
# Run every benchmark (pass --quick for small sizes) and rebuild benchmarks/README.md from the
# results_<area>.md tables each script writes. Usage: bash benchmarks/run_all.sh [--quick]
set -euo pipefail
cd "$(dirname "$0")/.."
for b in hook stokes swim rod flick sweep fit_recovery; do
  echo "== benchmarks/$b.py $*"
  python "benchmarks/$b.py" "$@"
done
python benchmarks/collect.py
