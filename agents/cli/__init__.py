"""The command-line programs: ``slewcrane-train`` (:mod:`agents.cli.train`, also ``python train.py``)
and ``slewcrane-evaluate`` (:mod:`agents.cli.evaluate`, also ``python evaluate.py``)."""
