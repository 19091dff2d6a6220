"""Controllers for SlewCrane: the shared ``predict`` protocol (:mod:`agents.base`), the classical
baselines (:mod:`agents.baselines`), trained SB3 policies (:mod:`agents.policy`; the shipped one
in ``agents/models/``), the one rollout loop and its reports (:mod:`agents.evaluation`), videos
(:mod:`agents.video`), SB3 training (:mod:`agents.rl`), RL Zoo configurations (:mod:`agents.zoo`)
and the command-line programs (:mod:`agents.cli`).

"spec §N" in the docstrings and comments is section N of ``docs/spec.md``.
"""
