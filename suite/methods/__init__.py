"""Methods: one module each, one registry (``METHODS``).

Adding a method: write a ``Method`` subclass decorated with ``@register`` (a module here, imported
below), or ship it in your own package under the ``mfis_suite.methods`` entry-point group
(``suite.methods.plugins``). Studies, commands and tests pick it up from ``METHODS``.
"""

from suite.methods import (  # noqa: F401
    distill,
    dqn,
    lawnmower,
    mf_lstm_dqn,
    pomo,
    ppo,
    qrdqn,
    recurrent_ppo,
    rollout,
    rw,
    sspg,
)
from suite.methods.base import METHODS, Budget, Learner, Method, learner, make, register
from suite.methods.plugins import ENTRY_POINT_GROUP, load_plugins

load_plugins()

__all__ = [
    "ENTRY_POINT_GROUP",
    "METHODS",
    "Budget",
    "Learner",
    "Method",
    "learner",
    "load_plugins",
    "make",
    "register",
]
