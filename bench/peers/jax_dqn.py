"""The fastest peer: a PureJaxRL-style DQN in JAX. The environment, the replay buffer and the
learner all run inside one `jax.jit`-compiled `lax.scan`, and `jax.vmap` runs several seeds
at once. Written for `ipd3qn`'s bench settings (batch 32, buffer 2000, learning starts 200,
one update per environment step, RMSProp lr 0.01 with rho 0.9 and eps 1e-7 inside the
square root as ipd3qn's, gamma 0.9, epsilon from 1 to 0.1 over 10,000 steps, hard target
update every 100 steps, mean squared TD error).

Environments:
- `cartpole`: gymnax CartPole-v1 (4 inputs, 2 actions);
- `maze`: the paper's 8x8 maze (maps/default-8x8.txt) with ipd3qn's `onehot` encoding
  (64 inputs, 4 actions; +100 goal, -10 obstacle and terminate, off the chart stays put,
  250-step limit), written here in jax.numpy, so that a 64-128-128-4 net trains on the same
  task as `ipd3qn --env maze --set env.encoding=onehot`.

Variants: `--double` (Double-Q targets), `--prioritized` (proportional prioritized replay,
alpha 0.6, beta 0.4 -> 1 by 0.001 per update, p = |delta| + 0.01; sampled by a cumulative
sum and a binary search, stratified, which on 2,000 slots is what XLA does best).

Prints one JSON line per run: compile seconds, run seconds, steps per second per seed and in
aggregate (seeds x steps / run seconds). Run it on one core (`taskset -c 0`, see run.sh):
on this 2-core machine XLA was slower on two.

Usage: jax_dqn.py --env cartpole --hidden 20 --seeds 8 --steps 100000 [--double] [--prioritized]
"""
import argparse
import json
import os
import time
from pathlib import Path

import jax
import jax.numpy as jnp
from jax import lax

CAP, BATCH, GAMMA, LR, RHO, EPS_RMS = 2000, 32, 0.9, 0.01, 0.9, 1e-7
LEARNING_STARTS, TARGET_PERIOD, EPS_END, EPS_STEPS = 200, 100, 0.1, 10_000
ALPHA, BETA0, BETA_INC, PRIO_EPS = 0.6, 0.4, 0.001, 0.01


class Maze:
    """ipd3qn's maze (env/maze.rs) with 4-connectivity and the onehot encoding."""

    moves = jnp.array([[-1, 0], [1, 0], [0, -1], [0, 1]])

    def __init__(self, path):
        rows = [line.strip() for line in Path(path).read_text().splitlines()]
        rows = [r for r in rows if r and not r.startswith(";")]
        self.h, self.w = len(rows), len(rows[0])
        cells = [(r, c, ch) for r, row in enumerate(rows) for c, ch in enumerate(row)]
        self.blocked = jnp.array([[ch == "#" for ch in row] for row in rows])
        self.start = jnp.array(next((r, c) for r, c, ch in cells if ch == "S"))
        self.goal = jnp.array(next((r, c) for r, c, ch in cells if ch == "G"))
        self.obs_size, self.num_actions = self.h * self.w, 4

    def obs(self, pos):
        return jax.nn.one_hot(pos[0] * self.w + pos[1], self.obs_size)

    def reset(self, key):
        state = (self.start, jnp.int32(0))
        return self.obs(self.start), state

    def step(self, key, state, action):
        """Returns (next observation after auto-reset, the step's own observation, state,
        reward, terminated, done), as CartPole below."""
        pos, t = state
        nxt = pos + self.moves[action]
        inside = (nxt[0] >= 0) & (nxt[0] < self.h) & (nxt[1] >= 0) & (nxt[1] < self.w)
        clipped = jnp.clip(nxt, 0, jnp.array([self.h - 1, self.w - 1]))
        hit = inside & self.blocked[clipped[0], clipped[1]]
        goal = inside & jnp.all(clipped == self.goal)
        pos = jnp.where(inside, clipped, pos)
        final_obs = self.obs(pos)
        reward = jnp.where(goal, 100.0, jnp.where(hit, -10.0, 0.0))
        t = t + 1
        done = goal | hit | (t >= 250)
        terminated = goal | hit
        # Auto-reset, as gymnax does.
        pos = jnp.where(done, self.start, pos)
        t = jnp.where(done, 0, t)
        return self.obs(pos), final_obs, (pos, t), reward, terminated, done


class CartPole:
    """gymnax CartPole-v1, with the same interface as Maze."""

    def __init__(self):
        import gymnax

        self.env, self.params = gymnax.make("CartPole-v1")
        self.obs_size, self.num_actions = 4, 2

    def reset(self, key):
        return self.env.reset(key, self.params)

    def step(self, key, state, action):
        obs, state, reward, terminated, truncated, info = self.env.step(key, state, action, self.params)
        return obs, info["final_observation"], state, reward, terminated, terminated | truncated


def init_net(key, sizes):
    params = []
    for i, o in zip(sizes[:-1], sizes[1:]):
        key, k = jax.random.split(key)
        bound = jnp.sqrt(6.0 / (i + o))  # Glorot uniform, as ipd3qn's
        params.append((jax.random.uniform(k, (i, o), minval=-bound, maxval=bound), jnp.zeros(o)))
    return params


def q_values(params, x):
    for w, b in params[:-1]:
        x = jax.nn.relu(x @ w + b)
    w, b = params[-1]
    return x @ w + b


def make_train(env, hidden, steps, double, prioritized):
    sizes = [env.obs_size, *hidden, env.num_actions]

    def loss_fn(params, target, batch, weights):
        obs, act, rew, nxt, term = batch
        q = jnp.take_along_axis(q_values(params, obs), act[:, None], axis=1)[:, 0]
        q_next_target = q_values(target, nxt)
        if double:
            a_star = jnp.argmax(q_values(params, nxt), axis=1)
            q_next = jnp.take_along_axis(q_next_target, a_star[:, None], axis=1)[:, 0]
        else:
            q_next = q_next_target.max(axis=1)
        y = lax.stop_gradient(rew + GAMMA * (1.0 - term) * q_next)
        delta = y - q
        return jnp.mean(weights * delta**2), delta

    def train(key):
        key, k_net, k_env = jax.random.split(key, 3)
        params = init_net(k_net, sizes)
        ms = jax.tree_util.tree_map(jnp.zeros_like, params)
        obs, env_state = env.reset(k_env)
        buf = dict(
            obs=jnp.zeros((CAP, env.obs_size)),
            act=jnp.zeros(CAP, jnp.int32),
            rew=jnp.zeros(CAP),
            nxt=jnp.zeros((CAP, env.obs_size)),
            term=jnp.zeros(CAP),
            prio=jnp.zeros(CAP),
        )
        carry = (params, params, ms, buf, env_state, obs, key, jnp.int32(0), jnp.float32(1.0), jnp.float32(BETA0))

        def step(carry, _):
            params, target, ms, buf, env_state, obs, key, t, max_prio, beta = carry
            key, k_eps, k_act, k_env, k_sample = jax.random.split(key, 5)
            eps = jnp.maximum(EPS_END, 1.0 - t / EPS_STEPS)
            greedy = jnp.argmax(q_values(params, obs))
            action = jnp.where(jax.random.uniform(k_eps) < eps, jax.random.randint(k_act, (), 0, env.num_actions), greedy)
            # `nxt` begins the next step (reset when the episode ended); the transition
            # stores the episode's own last observation, for bootstrapping at truncation.
            nxt, final_obs, env_state, reward, terminated, done = env.step(k_env, env_state, action)
            i = t % CAP
            buf = dict(
                obs=buf["obs"].at[i].set(obs),
                act=buf["act"].at[i].set(action),
                rew=buf["rew"].at[i].set(reward),
                nxt=buf["nxt"].at[i].set(final_obs),
                term=buf["term"].at[i].set(terminated.astype(jnp.float32)),
                prio=buf["prio"].at[i].set(max_prio),
            )
            size = jnp.minimum(t + 1, CAP)
            if prioritized:
                p = buf["prio"] ** ALPHA
                cum = jnp.cumsum(p)
                total = cum[-1]
                u = (jnp.arange(BATCH) + jax.random.uniform(k_sample, (BATCH,))) * (total / BATCH)
                idx = jnp.minimum(jnp.searchsorted(cum, u), size - 1)
                probs = p[idx] / total
                w = (size * probs) ** (-beta)
                weights = w / w.max()
            else:
                idx = jax.random.randint(k_sample, (BATCH,), 0, size)
                weights = jnp.ones(BATCH)
            batch = (buf["obs"][idx], buf["act"][idx], buf["rew"][idx], buf["nxt"][idx], buf["term"][idx])
            (_, delta), grads = jax.value_and_grad(loss_fn, has_aux=True)(params, target, batch, weights)
            learn = t + 1 >= LEARNING_STARTS
            new_ms = jax.tree_util.tree_map(lambda m, g: RHO * m + (1 - RHO) * g * g, ms, grads)
            new_params = jax.tree_util.tree_map(lambda w, g, m: w - LR * g / jnp.sqrt(m + EPS_RMS), params, grads, new_ms)
            params = jax.tree_util.tree_map(lambda a, b: jnp.where(learn, a, b), new_params, params)
            ms = jax.tree_util.tree_map(lambda a, b: jnp.where(learn, a, b), new_ms, ms)
            if prioritized:
                new_p = jnp.abs(delta) + PRIO_EPS
                buf["prio"] = jnp.where(learn, buf["prio"].at[idx].set(new_p), buf["prio"])
                max_prio = jnp.where(learn, jnp.maximum(max_prio, new_p.max()), max_prio)
                beta = jnp.where(learn, jnp.minimum(1.0, beta + BETA_INC), beta)
            sync = (t + 1) % TARGET_PERIOD == 0
            target = jax.tree_util.tree_map(lambda p_, q_: jnp.where(sync, p_, q_), params, target)
            carry = (params, target, ms, buf, env_state, nxt, key, t + 1, max_prio, beta)
            return carry, (reward, done)

        carry, (rewards, dones) = lax.scan(step, carry, None, length=steps)
        # A learning check beside the speed: the return per episode over the last fifth.
        last = steps // 5
        return rewards[-last:].sum() / jnp.maximum(1, dones[-last:].sum())

    return train


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--env", choices=["cartpole", "maze"], default="cartpole")
    ap.add_argument("--hidden", default="20", help="comma-separated hidden widths")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--steps", type=int, default=100_000, help="environment steps per seed")
    ap.add_argument("--double", action="store_true")
    ap.add_argument("--prioritized", action="store_true")
    ap.add_argument("--map", default=str(Path(__file__).resolve().parents[2] / "maps/default-8x8.txt"))
    a = ap.parse_args()
    hidden = [int(h) for h in a.hidden.split(",")]
    env = CartPole() if a.env == "cartpole" else Maze(a.map)
    train = make_train(env, hidden, a.steps, a.double, a.prioritized)
    keys = jax.random.split(jax.random.PRNGKey(0), a.seeds)
    t0 = time.perf_counter()
    compiled = jax.jit(jax.vmap(train)).lower(keys).compile()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    returns = compiled(keys).block_until_ready()
    run_s = time.perf_counter() - t0
    name = ("Double DQN" if a.double else "DQN") + (" + prioritized" if a.prioritized else "")
    print(json.dumps({
        "peer": f"JAX {name} (vmap over {a.seeds})",
        "env": a.env,
        "net": "-".join(str(s) for s in [env.obs_size, *hidden, env.num_actions]),
        "seeds": a.seeds,
        "steps": a.steps,
        "compile_seconds": round(compile_s, 2),
        "seconds": round(run_s, 3),
        "steps_per_second_per_seed": a.steps / run_s,
        "steps_per_second": a.seeds * a.steps / run_s,
        "mean_return_last_fifth": float(returns.mean()),
        "jax": jax.__version__,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }))


if __name__ == "__main__":
    main()
