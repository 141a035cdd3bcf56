"""The recurrent Q-network of MF-LSTM-DQN: (observation, mean action, admissible moves) → LSTM →
one Q per action, the inadmissible moves' at ``suite.methods.masking.FILL``."""

from __future__ import annotations

import torch
from torch import nn

from suite.methods.masking import admissible, masked


class LSTMQNetwork(nn.Module):
    """x → tanh(Linear) → LSTM → Linear → Q(·, a) for the 8 actions.

    :param input_dim: robot observation plus the 8-dim mean action and the 8 admissible moves.
    :param hidden_size: width of the input layer and of the LSTM.
    :param n_actions: number of actions.
    """

    def __init__(self, input_dim: int, hidden_size: int = 64, n_actions: int = 8) -> None:
        super().__init__()
        self.encoder = nn.Sequential(nn.Linear(input_dim, hidden_size), nn.Tanh())
        self.lstm = nn.LSTM(hidden_size, hidden_size, batch_first=True)
        self.head = nn.Linear(hidden_size, n_actions)

    def forward(
        self, x: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """x (B, T, input_dim) → Q (B, T, n_actions), final (h, c) each (1, B, hidden)."""
        out, state = self.lstm(self.encoder(x), state)
        return self.head(out), state


class RobotQNetworks(nn.Module):
    """One network per robot (the paper's Qⁱ, Eq. 7) or one shared by every robot.

    Inputs are laid out robot-major inside each batch row: x (B, n, T, d); the Q-values of the
    moves a row's last 8 entries mark inadmissible are ``FILL``, so every argmax and max (acting,
    the target) is over admissible moves.
    """

    def __init__(self, input_dim: int, hidden_size: int, n_robots: int, shared: bool) -> None:
        super().__init__()
        self.shared = shared
        self.n_robots = n_robots
        count = 1 if shared else n_robots
        self.nets = nn.ModuleList(LSTMQNetwork(input_dim, hidden_size) for _ in range(count))

    def forward(
        self, x: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """x (B, n, T, d) → Q (B, n, T, 8); state (h, c) each (1, B·n, hidden), robot-major."""
        q, state = self._values(x, state)
        return masked(q, admissible(x)), state

    def _values(
        self, x: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor] | None
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        b, n, t, d = x.shape
        if self.shared:
            q, state = self.nets[0](x.reshape(b * n, t, d), state)
            return q.reshape(b, n, t, -1), state
        if n != self.n_robots:
            raise ValueError(
                f"one network per robot was trained for {self.n_robots} robots, got {n}; "
                "train the shared variant (shared=True) to act for other team sizes"
            )
        qs, hs, cs = [], [], []
        for i, net in enumerate(self.nets):
            sub = None
            if state is not None:
                sub = (state[0].view(1, b, n, -1)[:, :, i], state[1].view(1, b, n, -1)[:, :, i])
                sub = (sub[0].contiguous(), sub[1].contiguous())
            q, (h, c) = net(x[:, i], sub)
            qs.append(q)
            hs.append(h)
            cs.append(c)
        h = torch.stack(hs, dim=2).reshape(1, b * n, -1)
        c = torch.stack(cs, dim=2).reshape(1, b * n, -1)
        return torch.stack(qs, dim=1), (h, c)
