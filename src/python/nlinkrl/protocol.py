"""The paper's evaluation protocol (section 2.3) for any controller written in Python, on the
module's environment, as `nlinkrl eval` runs it: n_test tests from initial states uniform in
+-x_init (the same states as `nlinkrl eval --seed SEED`), n_eval deterministic steps with no
termination, the test error e = max |q| over the last quarter (positions; or the full state),
a test failing at once when ||state||_inf exceeds 100 or is not finite, and a pass when at
least `required` (all) tests have e < chi_test."""
import numpy as np

__all__ = ["evaluate", "default_n_test"]


def default_n_test(links):
    """The tests per evaluation of the paper's task table: 50 for 1 and 2 links, 70 from 3 on."""
    return 50 if links <= 2 else 70


def evaluate(act, links=1, *, seed=0, n_test=None, n_eval=5000, required=None, test_error="positions",
             blowup=100.0, **options):
    """Run the protocol; act(states (B, 2N+2) float64) -> actions (B,) or (B, 1) in [-1, 1].

    Returns a dict: passed, tests, required, pass (bool), errors (inf: blown up). options are
    VectorEnv's model and task options (a policy's `env_options` or a training env's `options`)."""
    from . import VectorEnv

    if test_error not in ("positions", "state"):
        raise ValueError(f"test_error must be 'positions' or 'state', got {test_error!r}")
    options = dict(options)
    options.pop("links", None)
    n_test = default_n_test(links) if n_test is None else int(n_test)
    required = n_test if required is None else int(required)
    env = VectorEnv(links=links, num_envs=n_test, seed=seed, autoreset_mode="disabled", **options)
    chi = env.options["max_test_error"]
    obs, _ = env.reset()
    q = links + 1 if test_error == "positions" else env.state_dim
    error = np.zeros(n_test)
    dead = np.zeros(n_test, dtype=bool)
    first = (3 * n_eval + 3) // 4
    for step in range(1, n_eval + 1):
        a = np.asarray(act(obs), dtype=np.float64).reshape(n_test)
        obs = env.step(np.nan_to_num(a, nan=0.0))[0]
        norm = np.max(np.abs(obs), axis=1)
        bad = ~np.isfinite(norm) | (norm > blowup)
        if bad.any():
            dead |= bad
            obs[bad] = 0.0
            env.states[bad] = 0.0
        if step >= first:
            error = np.maximum(error, np.max(np.abs(obs[:, :q]), axis=1))
    error[dead] = np.inf
    passed = int(np.sum(error < chi))
    return {"passed": passed, "tests": n_test, "required": required, "pass": passed >= required,
            "errors": error, "max_test_error": chi, "seed": seed}
