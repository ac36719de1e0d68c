#!/usr/bin/python3
"""An independent reference for the 1- and 2-link tasks: DESIGN's cart-pendulum in numpy and PPO
written after Stable-Baselines3's PPO (ppo.py, on_policy_algorithm.py, rollout buffer,
ActorCriticPolicy) in PyTorch, with the paper's evaluation gate. It shares no code with
nlinkrl, so if the two learn at different speeds one of them departs from DESIGN/SB3.

  tools/reference/ppo_reference.py --seeds 0-9                 # 1 link: a line per seed, a summary
  tools/reference/ppo_reference.py --links 2 --seeds 0-9       # 2 links
  tools/reference/ppo_reference.py --check-env build/nlinkrl   # models vs `nlinkrl simulate`

Slow on purpose (plain Python, one environment, one thread): about 40 s per 1-link training,
a few minutes per 2-link one."""
import argparse
import math
import subprocess
import sys
import time

import numpy as np
import torch
from torch import nn

# DESIGN: cart 1 kg; link 0.1 kg, 1 m, centre of mass at L/2, inertia about its joint
# 0.5 m L^2; g = 9.81; 1-link task of DESIGN's table; RK4, one step of 0.02 s.
M_CART, M_LINK, L, G = 1.0, 0.1, 1.0, 9.81
J_JOINT = 0.5 * M_LINK * L * L
H = 0.02
N_EVAL = 5000
# DESIGN's task table: f_cart, chi_x, chi_phi, chi_test, w_p, n_learn, episode = n_steps,
# n_test, and RK4 substeps per 0.02 s (nlinkrl's defaults).
TASKS = {1: dict(f_max=12.0, chi_x=1.2, chi_phi=math.pi / 20, chi_test=0.2, w_p=0.5,
                 n_learn=80000, max_steps=1280, n_test=50, substeps=1),
         2: dict(f_max=40.0, chi_x=3.6, chi_phi=math.pi / 10, chi_test=0.5, w_p=0.5,
                 n_learn=150000, max_steps=1536, n_test=50, substeps=3)}


def derivative(s, f):
    """s = [x, phi, xdot, phidot] (rows: copies); phi > 0 tilts the tip towards -x."""
    x, phi, xd, phid = s.T
    a = M_LINK * L / 2
    # Lagrange: (M + m) xdd - a cos(phi) phidd = F - a sin(phi) phid^2
    #           -a cos(phi) xdd + J phidd = m g (L/2) sin(phi)
    m11, m12, m22 = M_CART + M_LINK, -a * np.cos(phi), J_JOINT
    r1 = f - a * np.sin(phi) * phid ** 2
    r2 = M_LINK * G * (L / 2) * np.sin(phi)
    det = m11 * m22 - m12 * m12
    xdd = (m22 * r1 - m12 * r2) / det
    phidd = (m11 * r2 - m12 * r1) / det
    return np.stack([xd, phid, xdd, phidd], axis=1)


def chain_derivative(s, f, n):
    """Any N, in absolute angles theta_k = phi_1 + .. + phi_k (Lagrange, planar chain):
         M_tot xdd - sum_k a_k cos(th_k) thdd_k = F - sum_k a_k sin(th_k) thd_k^2
         -a_k cos(th_k) xdd + sum_l b_kl [cos(th_k - th_l) thdd_l + sin(th_k - th_l) thd_l^2]
             = g a_k sin(th_k)
       a_k = m (L/2 + (N - k) L) (first moment of links k..N about joint k),
       b_kk = J + (N - k) m L^2, b_kl = L a_max(k,l) for k != l."""
    x, phi = s[:, 0], s[:, 1:n + 1]
    th, thd = np.cumsum(phi, axis=1), np.cumsum(s[:, n + 2:], axis=1)
    k = np.arange(1, n + 1)
    a = M_LINK * (L / 2 + (n - k) * L)
    b = L * a[np.maximum.outer(k, k) - 1]
    b[k - 1, k - 1] = J_JOINT + (n - k) * M_LINK * L * L
    c, sn = np.cos(th), np.sin(th)
    B = s.shape[0]
    A = np.zeros((B, n + 1, n + 1))
    rhs = np.zeros((B, n + 1))
    A[:, 0, 0] = M_CART + n * M_LINK
    A[:, 0, 1:] = A[:, 1:, 0] = -a * c
    dth = th[:, :, None] - th[:, None, :]
    A[:, 1:, 1:] = b * np.cos(dth)
    rhs[:, 0] = f - np.sum(a * sn * thd ** 2, axis=1)
    rhs[:, 1:] = G * a * sn - np.einsum("bkl,bl->bk", b * np.sin(dth), thd ** 2)
    acc = np.linalg.solve(A, rhs[:, :, None])[:, :, 0]
    phidd = np.diff(acc[:, 1:], axis=1, prepend=0.0)  # relative from absolute accelerations
    return np.concatenate([s[:, n + 1:], acc[:, :1], phidd], axis=1)


def model(n):
    """The derivative used for N links: the hand-derived closed form for one link."""
    return derivative if n == 1 else (lambda y, u: chain_derivative(y, u, n))


def rk4(s, f, deriv, substeps=1):
    h = H / substeps
    for _ in range(substeps):
        k1 = deriv(s, f)
        k2 = deriv(s + 0.5 * h * k1, f)
        k3 = deriv(s + 0.5 * h * k2, f)
        k4 = deriv(s + h * k3, f)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


class CartPendulum:
    def __init__(self, rng, n):
        self.rng, self.n, self.task = rng, n, TASKS[n]
        self.reset()

    def reset(self):
        self.s = self.rng.uniform(-0.05, 0.05, size=2 * self.n + 2)
        self.steps = 0
        return self.s.astype(np.float32)

    def step(self, action):
        t, n = self.task, self.n
        f = float(np.clip(action, -1.0, 1.0)) * t["f_max"]
        self.s = rk4(self.s[None, :], f, model(n), t["substeps"])[0]
        self.steps += 1
        x, phi = self.s[0], self.s[1:n + 1]
        tip_x = x - L * np.sum(np.sin(np.cumsum(phi)))
        reward = (1 - t["w_p"] * abs(tip_x) / t["chi_x"]
                  - (1 - t["w_p"]) * np.sum(np.abs(phi)) / (n * t["chi_phi"]))
        terminated = abs(x) > t["chi_x"] or bool(np.any(np.abs(phi) > t["chi_phi"]))
        truncated = not terminated and self.steps >= t["max_steps"]
        return self.s.astype(np.float32), float(reward), terminated, truncated


def mlp(inputs, out, gain_out):
    net = nn.Sequential(nn.Linear(inputs, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(), nn.Linear(64, out))
    for i, layer in enumerate(l for l in net if isinstance(l, nn.Linear)):
        nn.init.orthogonal_(layer.weight, gain=math.sqrt(2) if i < 2 else gain_out)
        nn.init.zeros_(layer.bias)
    return net


class Policy(nn.Module):
    def __init__(self, inputs):
        super().__init__()
        self.actor = mlp(inputs, 1, 0.01)
        self.critic = mlp(inputs, 1, 1.0)
        self.log_std = nn.Parameter(torch.zeros(1))

    def dist(self, obs):
        return torch.distributions.Normal(self.actor(obs), self.log_std.exp())


def evaluate(policy, seed, n):
    """The paper's protocol as one batch: deterministic, no termination, last quarter."""
    t = TASKS[n]
    rng = np.random.default_rng(seed)
    s = rng.uniform(-0.05, 0.05, size=(t["n_test"], 2 * n + 2))
    err = np.zeros(t["n_test"])
    dead = np.zeros(t["n_test"], dtype=bool)
    with torch.no_grad():
        for i in range(1, N_EVAL + 1):
            a = policy.actor(torch.as_tensor(s, dtype=torch.float32)).numpy()[:, 0]
            s = rk4(s, np.clip(a, -1, 1) * t["f_max"], model(n), t["substeps"])
            norm = np.abs(s).max(axis=1)
            bad = ~np.isfinite(norm) | (norm > 100)
            dead |= bad
            s[bad] = 0.0
            if i >= (3 * N_EVAL + 3) // 4:
                err = np.maximum(err, np.where(dead, np.inf, norm))
    return int(np.sum(~dead & (err < t["chi_test"])))


def train(seed, n=1, batch=64, epochs=10, gamma=0.99, lam=0.95, clip=0.2, vf_coef=0.5,
          max_grad_norm=0.5, lr=5e-4):
    task = TASKS[n]
    budget, n_steps = task["n_learn"], task["max_steps"]
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    policy = Policy(2 * n + 2)
    opt = torch.optim.Adam(policy.parameters(), lr=lr, eps=1e-5)
    env = CartPendulum(rng, n)
    obs, episode_start = env.reset(), True
    t, last_loss, evals = 0, None, 0
    while t < budget:
        b_obs, b_act, b_rew, b_start, b_val, b_logp = [], [], [], [], [], []
        for _ in range(n_steps):
            with torch.no_grad():
                o = torch.as_tensor(obs)[None, :]
                d = policy.dist(o)
                a = d.sample()
                logp = d.log_prob(a).sum(-1)
                v = policy.critic(o)[0, 0]
            new_obs, r, term, trunc = env.step(a.item())
            if trunc:  # SB3: bootstrap a time-limit truncation with V(terminal observation)
                with torch.no_grad():
                    r += gamma * policy.critic(torch.as_tensor(new_obs)[None, :])[0, 0].item()
            b_obs.append(obs); b_act.append(a.item()); b_rew.append(r); b_start.append(episode_start)
            b_val.append(v.item()); b_logp.append(logp.item())
            episode_start = term or trunc
            obs = env.reset() if episode_start else new_obs
            t += 1
        with torch.no_grad():
            last_v = policy.critic(torch.as_tensor(obs)[None, :])[0, 0].item()
        # GAE(lambda) as SB3's RolloutBuffer.compute_returns_and_advantage.
        adv = np.zeros(n_steps, dtype=np.float32)
        gae = 0.0
        for i in reversed(range(n_steps)):
            if i == n_steps - 1:
                nonterminal, next_v = 1.0 - float(episode_start), last_v
            else:
                nonterminal, next_v = 1.0 - float(b_start[i + 1]), b_val[i + 1]
            delta = b_rew[i] + gamma * next_v * nonterminal - b_val[i]
            gae = delta + gamma * lam * nonterminal * gae
            adv[i] = gae
        ret = adv + np.array(b_val, dtype=np.float32)
        mean_reward = float(np.mean(b_rew))
        if mean_reward > 0.9 and last_loss is not None and last_loss < 0.01:
            evals += 1
            passed = evaluate(policy, seed * 1000 + evals, n)
            if passed == task["n_test"]:
                return True, t, evals
        O = torch.as_tensor(np.array(b_obs))
        A = torch.as_tensor(np.array(b_act, dtype=np.float32))[:, None]
        LP = torch.as_tensor(np.array(b_logp, dtype=np.float32))
        ADV = torch.as_tensor(adv)
        RET = torch.as_tensor(ret)
        for _ in range(epochs):
            perm = torch.as_tensor(rng.permutation(n_steps))
            for k in range(0, n_steps, batch):
                idx = perm[k:k + batch]
                d = policy.dist(O[idx])
                logp = d.log_prob(A[idx]).sum(-1)
                values = policy.critic(O[idx])[:, 0]
                a_mb = ADV[idx]
                a_mb = (a_mb - a_mb.mean()) / (a_mb.std() + 1e-8)
                ratio = torch.exp(logp - LP[idx])
                pg = -torch.min(a_mb * ratio, a_mb * torch.clamp(ratio, 1 - clip, 1 + clip)).mean()
                vf = nn.functional.mse_loss(RET[idx], values)
                loss = pg + vf_coef * vf  # entropy coefficient 0
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(policy.parameters(), max_grad_norm)
                opt.step()
        last_loss = loss.item()  # SB3 logs the last minibatch's loss as train/loss
    return False, t, evals


def check_env(nlinkrl):
    """Both numpy models against `nlinkrl simulate` (constant force from a tilted state)."""
    ok = True
    for n, name, deriv, state in [
            (1, "1-link closed form", derivative, [0.1, 0.05, -0.2, 0.3]),
            (1, "chain, N = 1", lambda y, u: chain_derivative(y, u, 1), [0.1, 0.05, -0.2, 0.3]),
            (2, "chain, N = 2", lambda y, u: chain_derivative(y, u, 2), [0.1, 0.05, -0.03, -0.2, 0.3, 0.1])]:
        out = subprocess.run([nlinkrl, "simulate", "--links", str(n), "--state=" + ",".join(map(str, state)),
                              "--force", "3", "--steps", "50"], capture_output=True, text=True, check=True)
        rows = [list(map(float, l.split(","))) for l in out.stdout.splitlines()[1:] if l.strip()]
        s, worst = np.array([state]), 0.0
        for row in rows[1:]:
            s = rk4(s, 3.0, deriv, TASKS[n]["substeps"])
            worst = max(worst, float(np.abs(s[0] - np.array(row[1:])).max()))
        print(f"{name}: max |numpy - nlinkrl| over {len(rows) - 1} steps: {worst:.3g}")
        ok = ok and worst < 1e-9
    return ok


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", default="0-9", help="range a-b or a comma list")
    p.add_argument("--links", type=int, default=1, choices=sorted(TASKS), help="number of links")
    p.add_argument("--check-env", metavar="NLINKRL", help="compare the model with nlinkrl simulate")
    a = p.parse_args()
    torch.set_num_threads(1)
    if a.check_env:
        sys.exit(0 if check_env(a.check_env) else 1)
    if "-" in a.seeds:
        lo, hi = map(int, a.seeds.split("-"))
        seeds = range(lo, hi + 1)
    else:
        seeds = [int(x) for x in a.seeds.split(",")]
    done = []
    for seed in seeds:
        t0 = time.time()
        ok, steps, evals = train(seed, a.links)
        done.append((ok, steps))
        print(f"seed {seed}: {'success' if ok else 'no success'} at {steps} timesteps, "
              f"{evals} evaluation(s), {time.time() - t0:.1f} s", flush=True)
    ok = sorted(s for good, s in done if good)
    if ok:
        print(f"{len(ok)}/{len(done)} successes; timesteps mean {np.mean(ok):.0f}, median "
              f"{np.median(ok):.0f}, min {ok[0]}, max {ok[-1]}")
    else:
        print(f"0/{len(done)} successes")


if __name__ == "__main__":
    main()
