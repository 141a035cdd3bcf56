"""The committed record's life, in one place: ``python -m suite.record``.

- ``audit``: every study's stored cells against today's sweep and code, without rerunning;
  each finding named for what it is (damaged, mismatched, stale, missing, foreign);
- ``verify``: cells drawn at random (or named) rerun with today's code, their rows compared
  with the stored ones to the policy's tolerance;
- ``rekey``: today's keys and fingerprints for every stored cell, without rerunning (after a
  refactor that ``verify`` shows computes the same);
- ``promote``: a finished remake (``remake/``) moved over the record;
- ``pages``: ``docs/RECORD.md``, the README's headline and ``.gitignore``'s allow-list.

The record's policy (its studies, seeds, size limit, tolerance) is ``policy.toml`` here
(``suite.study.policy``). Only the cell store (``suite.study.store``) writes cell records.
"""
