"""Methods: one module each, one registry (``METHODS``).

Adding a method: write a ``Method`` subclass decorated with ``@register`` (a module here, imported
below), or ship it in your own package under the ``mfis_suite.methods`` entry-point group
(``suite.methods.plugins``). Studies, commands and tests pick it up from ``METHODS``.
"""

# the registry's order is the order these modules first import (the rows, tables and figures list
# methods in it): rollout, the PPO family, then the rest by name
from suite.methods import rollout  # noqa: F401, I001
from suite.methods import ppo, ppo_imitation, ppo_residual  # noqa: F401, I001
from suite.methods import (  # noqa: F401, I001
    certified,
    distill,
    dqn,
    exact,
    lawnmower,
    mf_lstm_dqn,
    pomo,
    qrdqn,
    recurrent_ppo,
    rw,
    sequential,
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
