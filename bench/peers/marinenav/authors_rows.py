"""The authors' own evaluation of Lin, McConnell and Englot (IROS 2023), one setting, in their
code: `run_experiments.py` executed as written except for its list of settings, so that its
eight agents (adaptive IQN, IQN at CVaR 0.25/0.5/0.75/1.0, DQN, APF, BA; the pretrained models
of seed 3) run interleaved on their envs seeded 15 exactly as the script runs them.

    python authors_rows.py CHECKOUT OBSTACLES CORES OUT.json [EPISODES [SEED]]

EPISODES (500) and SEED (15) replace the script's `num = 500` and `seed = 15` when given
(`ipd3qn marinenav-bench --authors` passes its own).

Needs the requirements of requirements-authors.txt (CPU torch). Run from any directory: it
changes into a private directory that links every entry of CHECKOUT (the script expects
`pretrained_models/` and its modules there) but has its own `experiment_data/`, where the
script writes. (The script names its file by the second it started, and dumps it every 10
episodes: two settings started in the same second, as `marinenav-bench --authors` starts
them, would write one file, and one would read the other's rows.) Writes OUT.json: for each agent its success rate, collision rate, out of
area rate, mean time and energy over the successful episodes, and its mean compute time per
action, over the script's 500 episodes.
"""

import glob
import json
import os
import pathlib
import shutil
import sys
import tempfile
import warnings

import numpy as np

np.infty = np.inf
warnings.simplefilter("ignore")


def main():
    checkout, n_obs, n_cores, out = pathlib.Path(sys.argv[1]).resolve(), int(sys.argv[2]), int(sys.argv[3]), pathlib.Path(sys.argv[4]).resolve()
    episodes = int(sys.argv[5]) if len(sys.argv) > 5 else 500
    seed = int(sys.argv[6]) if len(sys.argv) > 6 else 15
    work = pathlib.Path(tempfile.mkdtemp(prefix="authors-rows-"))
    for entry in checkout.iterdir():
        if entry.name != "experiment_data":
            (work / entry.name).symlink_to(entry)
    os.chdir(work)
    sys.path.insert(0, str(work))
    os.makedirs("experiment_data", exist_ok=True)
    before = set(glob.glob("experiment_data/exp_data_*.json"))
    text = pathlib.Path("run_experiments.py").read_text()
    settings = "for n_obs,n_cores in [[10,8],[6,4]]:"
    assert settings in text, "run_experiments.py is not e77bbbf's"
    text = text.replace(settings, f"for n_obs,n_cores in [[{n_obs},{n_cores}]]:")
    for was, now in [("    num = 500\n", f"    num = {episodes}\n"), ("    seed = 15 # PRNG", f"    seed = {seed} # PRNG")]:
        assert was in text, "run_experiments.py is not e77bbbf's"
        text = text.replace(was, now)
    exec(compile(text, "run_experiments.py", "exec"), {"__name__": "__main__"})
    (data_file,) = set(glob.glob("experiment_data/exp_data_*.json")) - before
    data = json.loads(pathlib.Path(data_file).read_text())
    rows = {}
    for name, d in data.items():
        success = np.array(d["success"], dtype=float)
        ok = np.where(success == 1)[0]
        out_of_area = np.array(d["out_of_area"], dtype=float)
        rows[name] = {
            "episodes": len(success),
            "success": float(success.mean()),
            "out_of_area": float(out_of_area.mean()),
            # Neither reached nor out of the area, within 1,000 actions: a collision.
            "collision": float(np.mean([not s and not o and len(ep["robot"]["action_history"]) < 1000 for ep, s, o in zip(d["ep_data"], d["success"], d["out_of_area"])])),
            "time_s": float(np.mean(np.array(d["time"])[ok])),
            "energy": float(np.mean(np.array(d["energy"])[ok])),
            "compute_us": float(1e6 * np.mean(d["computation_times"])),
        }
    os.chdir(checkout)
    shutil.rmtree(work)
    out.write_text(json.dumps({"obstacles": n_obs, "cores": n_cores, "seed": seed, "source": "RobustFieldAutonomyLab/Distributional_RL_Navigation e77bbbf run_experiments.py", "rows": rows}, indent=1) + "\n")
    print(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
