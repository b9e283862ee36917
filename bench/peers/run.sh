#!/usr/bin/env bash
# Runs ipd3qn's bench and the Python peers in one go and writes the side-by-side table
# (printed, and saved as target/bench-peers.md).
# Then runs issue #12's side-by-side measurements (network update against PyTorch, end to
# end and multi-seed against the JAX peer; bench/peers/side_by_side.py), saved as
# target/bench-side-by-side.md.
# Usage: bench/peers/run.sh [VENV] [STEPS] [JAX_VENV] [--quick]
#   (VENV default ../peers-venv, JAX_VENV ../jax-venv, both beside the repo: gymnax wants
#   another gymnasium than the torch peers, so JAX has its own venv)
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=${1:-../peers-venv}
steps=${2:-20000}
jax_venv=${3:-../jax-venv}
quick=${4:-}
if [[ ! -x $venv/bin/python ]]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q -r bench/peers/requirements.txt
fi
if [[ ! -x $jax_venv/bin/python ]]; then
  python3 -m venv "$jax_venv"
  "$jax_venv/bin/pip" install -q -r bench/peers/requirements-jax.txt
fi
cargo build --release -q
ours=$(target/release/ipd3qn bench --env cartpole-v1 --algos dqn,ipd3qn --steps 200000 --repeat 3 --json)
sb3=$(OMP_NUM_THREADS=1 "$venv/bin/python" bench/peers/sb3_dqn.py "$steps")
torch=$(OMP_NUM_THREADS=1 "$venv/bin/python" bench/peers/torch_dqn.py "$steps")
python3 - "$ours" "$sb3" "$torch" <<'PY' | tee target/bench-peers.md
import json, sys
ours = json.loads(sys.argv[1]); sb3 = json.loads(sys.argv[2]); torch = json.loads(sys.argv[3])
print("| implementation | env | steps | steps/s | vs SB3 DQN |")
print("|---|---|---|---|---|")
base = sb3["steps_per_second"]
for r in ours:
    print(f"| ipd3qn {r['algo']} (Rust) | {r['env']} | {r['steps']} | {r['steps_per_second']:.0f} | {r['steps_per_second'] / base:.0f}x |")
for p in (sb3, torch):
    print(f"| {p['peer']} | {p['env']} | {p['steps']} | {p['steps_per_second']:.0f} | {p['steps_per_second'] / base:.1f}x |")
PY
python3 bench/peers/side_by_side.py "$venv/bin/python" "$jax_venv/bin/python" $quick | tee target/bench-side-by-side.md
