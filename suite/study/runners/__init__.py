"""How each kind of cell runs: one module per kind, ``run(cell) -> rows`` (``RUNNERS``).

A cell's code fingerprint (``suite.study.fingerprint``) holds its kind's runner module and what it
imports, with its method's module, so an edit to one kind's runner reruns that kind's cells only.
A runner reads a cell's settings by their names (``suite.study.spec.expand`` makes them).
"""

#: a cell's kind → the module whose ``run(cell)`` makes its rows
RUNNERS = {
    "evaluate": "suite.study.runners.evaluate",
    "optimality": "suite.study.runners.optimality",
    "convergence": "suite.study.runners.convergence",
    "scaling": "suite.study.runners.scaling",
    "protocol": "suite.study.runners.protocol",
    "certify": "suite.study.runners.certify",
}
