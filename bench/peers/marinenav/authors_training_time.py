"""The authors' IQN training (Lin, McConnell and Englot, IROS 2023), timed on this machine for a
short run and scaled to their 3,000,000 steps.

    python authors_training_time.py CHECKOUT STEPS OUT.json

Runs `train_IQN_model.py`'s `run_trial` setup in their code: the training env seeded as their
seed 3 with their curriculum, their 30 evaluation envs (seed 348), `IQNAgent(26, 9, seed=103)`
and its `learn` loop with its evaluation every 10,000 learning steps. Two things differ, both
so that the short run costs per step what the long one does: epsilon follows their schedule
for 3,000,000 steps (not for STEPS), and the run stops after STEPS steps. Their loop learns
every 4 steps only after 10,000 steps, so the scaled time is the first 10,000 steps' time plus
(3,000,000 - 10,000) times the mean time per step after them (evaluations included, which
come at the same rate throughout). Needs requirements-authors.txt (CPU torch); run with
OMP_NUM_THREADS=1 for one core.
"""

import json
import os
import pathlib
import sys
import time
import warnings

import numpy as np

np.infty = np.inf
warnings.simplefilter("ignore")

# Their evaluation saves ragged lists (per-episode histories) with np.savez, which NumPy 1.24+
# refuses; store those as object arrays, as older NumPy did on its own.
_savez = np.savez


def _savez_ragged(file, *args, **kwds):
    def array(v):
        try:
            return np.asanyarray(v)
        except ValueError:
            out = np.empty(len(v), dtype=object)
            out[:] = [np.asanyarray(x, dtype=object) for x in v]
            return out

    return _savez(file, *map(array, args), **{k: array(v) for k, v in kwds.items()})


np.savez = _savez_ragged

TOTAL = 3_000_000
WARMUP = 10_000


class Stop(Exception):
    pass


def main():
    checkout, steps, out = pathlib.Path(sys.argv[1]).resolve(), int(sys.argv[2]), pathlib.Path(sys.argv[3]).resolve()
    assert steps > WARMUP, f"give more than {WARMUP} steps"
    os.chdir(checkout)
    sys.path.insert(0, str(checkout))
    sys.path.insert(0, str(checkout / "thirdparty"))
    import gym  # noqa: F401

    import marinenav_env.envs.marinenav_env as marinenav_env
    import train_IQN_model as theirs
    from thirdparty import IQNAgent

    schedule = dict(timesteps=[0, 1000000, 2000000], num_cores=[4, 6, 8], num_obstacles=[6, 8, 10], min_start_goal_dis=[30.0, 35.0, 40.0])
    train_env = marinenav_env.MarineNavEnv(seed=3, schedule=schedule)
    eval_env = marinenav_env.MarineNavEnv(seed=348)
    eval_config = theirs.create_eval_configs(eval_env)
    agent = IQNAgent(train_env.get_state_space_dimension(), train_env.get_action_space_dimension(), device="cpu", seed=103)
    agent.linear_eps = lambda _total: IQNAgent.linear_eps(agent, TOTAL)

    marks = {}
    step = train_env.step

    def timed_step(action):
        n = agent.current_timestep
        if n == WARMUP:
            marks["warm"] = time.perf_counter()
        if n == steps:
            marks["end"] = time.perf_counter()
            raise Stop
        return step(action)

    train_env.step = timed_step
    log = pathlib.Path(out).with_suffix(".evals")
    log.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    try:
        agent.learn(total_timesteps=TOTAL, train_env=train_env, eval_env=eval_env, eval_config=eval_config, eval_freq=10000, eval_log_path=str(log), verbose=False)
    except Stop:
        pass
    warm_s = marks["warm"] - start
    per_step = (marks["end"] - marks["warm"]) / (steps - WARMUP)
    scaled = warm_s + (TOTAL - WARMUP) * per_step
    result = {
        "source": "RobustFieldAutonomyLab/Distributional_RL_Navigation e77bbbf train_IQN_model.py (IQNAgent.learn)",
        "steps_run": steps,
        "warmup_seconds": warm_s,
        "seconds_per_step_after_warmup": per_step,
        "scaled_seconds_3m_steps": scaled,
        "torch_threads": __import__("torch").get_num_threads(),
    }
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
