#!/usr/bin/env bash
# Run every benchmark (pass --quick for small sizes) and rebuild benchmarks/README.md from the
# results_<area>.md tables each script writes. Usage: bash benchmarks/run_all.sh [--quick]
set -euo pipefail
cd "$(dirname "$0")/.."
for b in hook stokes swim rod flick flick_floquet flick_rigid_kh sweep fit_recovery compilation; do
  echo "== benchmarks/$b.py $*"
  python "benchmarks/$b.py" "$@"
done
# side by side with PyElastica: only where the bench extra is installed (pip install ".[bench]")
if python -c "import elastica" 2>/dev/null; then
  echo "== benchmarks/peers.py $*"
  python benchmarks/peers.py "$@"
  echo "== benchmarks/peers_resolution.py $*"
  python benchmarks/peers_resolution.py "$@"
fi
# the helix study runs by stages (long): python benchmarks/helix.py study|pitch|swimmer|body|report
# the coupled onset studies (long, an onset search each): flick_onset_trace.py case|report,
# flick_onset_direct.py, flick_floquet_resolution.py [--search], flick_floquet_geometry.py
# (commands in their results files); the flick's resolution study: flick_resolution.py;
# what sets the coupled stepper's step: flick_steps.py
python benchmarks/collect.py
