"""Issue #12's measurements in one run, side by side, so that a slow moment of this shared
machine slows both sides of every ratio alike. Standard library only; it drives
`target/release/ipd3qn` and the peers' own venvs.

1. The network update alone (Double-DQN, batch 32, one thread pinned to core 0): ipd3qn's
   `bench --update-only` against `torch_update.py`, interleaved round by round.
2. End to end, one core, against the JAX peer (`jax_dqn.py`): CartPole-v1 with 4-20-2, and
   the one-hot 8x8 maze with 64-128-128-4; one seed and vmapped over 8 seeds.
3. Multi-seed throughput: `compare --jobs 1` and `--jobs 2` (aggregate training env steps
   over the command's wall time), against JAX's best vmapped aggregate (one core or two).

Usage: side_by_side.py TORCH_PYTHON JAX_PYTHON [--quick]   (prints markdown; run.sh saves it)
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
IPD3QN = str(ROOT / "target/release/ipd3qn")
PEERS = ROOT / "bench/peers"
ONE_CORE = ["taskset", "-c", "0"]
ENV1 = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")

torch_py, jax_py = sys.argv[1], sys.argv[2]
quick = "--quick" in sys.argv
ROUNDS = 3 if quick else 5
UPDATES = 1000 if quick else 2000
SHAPES = ["4,20,2", "64,20,4", "64,64,64,4", "64,128,128,4"]
DOUBLE = ["--algos", "dqn", "--set", "agent.double_q=true"]


def run(cmd, env=ENV1):
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return out


def ours_update(shape):
    out = run(ONE_CORE + [IPD3QN, "bench", "--update-only", "--shape", shape, "--batch", "32",
                          "--updates", str(UPDATES), "--repeat", "1", "--json", *DOUBLE])
    row = json.loads(out)[0]
    return 1e6 / row["updates_per_second"]


def torch_update(shapes):
    out = run(ONE_CORE + [torch_py, str(PEERS / "torch_update.py"), "--updates", str(UPDATES),
                          "--rounds", "1", *shapes])
    return {r["net"]: r["us_per_update"] for r in map(json.loads, out.splitlines())}


print("## 1. Network update alone: Double-DQN, batch 32, one thread\n")
ours = {s: [] for s in SHAPES}
torch = {s: [] for s in SHAPES}
for _ in range(ROUNDS):
    for s in SHAPES:
        ours[s].append(ours_update(s))
    t = torch_update(SHAPES)
    for s in SHAPES:
        torch[s].append(t[s.replace(",", "-")])
print(f"Medians of {ROUNDS} interleaved rounds of {UPDATES} updates each.\n")
print("| net | ipd3qn us/update | PyTorch us/update | ipd3qn vs PyTorch |")
print("|---|---|---|---|")
for s in SHAPES:
    o, t = statistics.median(ours[s]), statistics.median(torch[s])
    print(f"| {s.replace(',', '-')} | {o:.1f} ({min(ours[s]):.1f}-{max(ours[s]):.1f}) "
          f"| {t:.1f} ({min(torch[s]):.1f}-{max(torch[s]):.1f}) | {t / o:.1f}x |")
sys.stdout.flush()


def ours_e2e(env_args, algo_args, steps):
    out = run(ONE_CORE + [IPD3QN, "bench", *env_args, *algo_args, "--steps", str(steps),
                          "--repeat", "1", "--json"])
    return json.loads(out)[0]["steps_per_second"]


def jax_e2e(args, steps, seeds, cores=ONE_CORE):
    out = run(cores + [jax_py, str(PEERS / "jax_dqn.py"), *args, "--seeds", str(seeds),
                       "--steps", str(steps)])
    return json.loads(out.splitlines()[-1])


CARTPOLE = (["--env", "cartpole-v1"], ["--env", "cartpole", "--hidden", "20"])
MAZE = (["--env", "maze", "--encoding", "onehot", "--set", "agent.hidden=[128,128]"],
        ["--env", "maze", "--hidden", "128,128"])
cases = [
    ("CartPole-v1, 4-20-2", CARTPOLE, 20_000 if quick else 100_000, 200_000),
    ("maze one-hot, 64-128-128-4", MAZE, 5_000 if quick else 20_000, 20_000 if quick else 50_000),
]
variants = [
    ("Double DQN", DOUBLE, ["--double"]),
    ("Double DQN + prioritized", ["--algos", "pd2qn"], ["--double", "--prioritized"]),
]
print("\n## 2. End to end on one core: ipd3qn against the JAX peer\n")
print("Environment steps per second, one update per step, batch 32, buffer 2000. JAX: after "
      "compilation (its compile time in brackets); `vmap 8`: aggregate over 8 seeds.\n")
print("| task | variant | ipd3qn 1 seed | JAX 1 seed | JAX vmap 8 (aggregate) | ipd3qn vs JAX best |")
print("|---|---|---|---|---|---|")
best_jax = {}
for task, (our_env, jax_env), jax_steps, our_steps in cases:
    for name, our_algo, jax_flags in variants:
        o = ours_e2e(our_env, our_algo, our_steps)
        j1 = jax_e2e(jax_env + jax_flags, jax_steps, 1)
        j8 = jax_e2e(jax_env + jax_flags, jax_steps // 4, 8)
        best = max(j1["steps_per_second"], j8["steps_per_second"])
        best_jax.setdefault(task, []).append(j8)
        print(f"| {task} | {name} | {o:,.0f} | {j1['steps_per_second']:,.0f} ({j1['compile_seconds']} s) "
              f"| {j8['steps_per_second']:,.0f} ({j8['compile_seconds']} s) | {o / best:.1f}x |")
        sys.stdout.flush()


def compare_throughput(env_args, seeds, episodes, jobs):
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        run([IPD3QN, "compare", *env_args, *DOUBLE, "--set", "train.eval_every=0",
             "--seeds", str(seeds), "--episodes", str(episodes), "--jobs", str(jobs), "--out", out])
        wall = time.perf_counter() - t0
        steps = 0
        for csv in Path(out).glob("*/seed-*/episodes.csv"):
            header, *rows = csv.read_text().splitlines()
            steps += int(rows[-1].split(",")[header.split(",").index("env_steps")])
    return steps / wall


print("\n## 3. Multi-seed throughput on this 2-core machine\n")
print("ipd3qn: `compare` Double DQN over the seeds, aggregate training env steps over the "
      "command's wall time (tables and figures included). JAX: Double DQN vmapped over 8 "
      "seeds, on one core and on both; its best counts.\n")
print("| task | ipd3qn --jobs 1 | ipd3qn --jobs 2 | jobs 2 vs 1 | JAX vmap 8, 1 core | JAX vmap 8, 2 cores | ipd3qn --jobs 2 vs JAX best |")
print("|---|---|---|---|---|---|---|")
multi = [
    ("CartPole-v1, 4-20-2", CARTPOLE, 4, 300 if quick else 1500, 20_000 if quick else 50_000),
    ("maze one-hot, 64-128-128-4", MAZE, 4, 100 if quick else 300, 4_000 if quick else 10_000),
]
for task, (our_env, jax_env), seeds, episodes, jax_steps in multi:
    j1 = best_jax[task][0]["steps_per_second"]
    j2 = jax_e2e(jax_env + ["--double"], jax_steps, 8, cores=[])["steps_per_second"]
    a = compare_throughput(our_env, seeds, episodes, 1)
    b = compare_throughput(our_env, seeds, episodes, 2)
    print(f"| {task} | {a:,.0f} | {b:,.0f} | {b / a:.2f}x | {j1:,.0f} | {j2:,.0f} | {b / max(j1, j2):.1f}x |")
    sys.stdout.flush()
