#!/usr/bin/env bash
# Create .bench_venv with the peer IK solvers of `make bench` (TRAC-IK, Robotics Toolbox, DAQP),
# kept apart from the product's .venv so its dependencies stay lean; later runs return at once.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=.bench_venv
stamp=$venv/.setup-complete
requirements=benchmarks/requirements-peers.txt
want=$(cat "$requirements" scripts/setup_bench_env.sh | sha256sum | cut -d' ' -f1)
if [[ -f $stamp && $(cat "$stamp") == "$want" ]]; then
  exit 0
fi
echo "setup: installing the peer solvers into $venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$requirements"
"$venv/bin/python" -c 'import pytracik, roboticstoolbox, daqp'
echo "$want" > "$stamp"
