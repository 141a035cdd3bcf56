"""Speed only: each SB3 learner's training with its 4 worlds against 16 worlds with the update
schedule scaled to keep gradient steps per robot-step (PPO and RecurrentPPO ``n_steps`` / 4; DQN
and QR-DQN ``gradient_steps`` x 4), on the Fig. 5 world with 7 robots and 20 moves each.

    python tools/worlds_probe.py [ROBOT_STEPS]   # default 30,000; run it alone on the machine

It times one run of each; it says nothing about what the learners learn (docs/bench.md).
"""

import sys
import time

import torch

from suite.env import EnvConfig
from suite.methods import METHODS

SCALED = {
    "ppo": {"n_steps": 32},
    "recurrent_ppo": {"n_steps": 16},
    "dqn": {"gradient_steps": 4},
    "qrdqn": {"gradient_steps": 4},
}


def main(steps: int) -> None:
    torch.set_num_threads(1)
    config = EnvConfig(height=19, width=19, n_robots=7, budget=20, obs_mode="local")
    METHODS["ppo"].train(config, 3000, seed=0)  # warm-up: imports and first allocations
    for name, scaled in SCALED.items():
        seconds = []
        for worlds, hyperparameters in ((4, None), (16, scaled)):
            start = time.perf_counter()
            METHODS[name].train(
                config, steps, seed=0, hyperparameters=hyperparameters, n_worlds=worlds
            )
            seconds.append(time.perf_counter() - start)
        print(
            f"{name:14s} 4 worlds {seconds[0]:6.1f} s   16 worlds (scaled) {seconds[1]:6.1f} s"
            f"   speed-up {seconds[0] / seconds[1]:.2f}x",
            flush=True,
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 30_000)
