"""The one definition of the step, which the env shells evaluate (spec §7).

=================  =====================================================================================
module             what it defines
=================  =====================================================================================
``layout``         the output rows every env reads from the plant (affine in the state); the observation table
``maps``           a control step and the outputs folded into one matrix (:class:`~.maps.TaskMaps`)
``plant``          the plant interface, batched ``step(x, u)``, and its folded affine implementation
``kernels``        the step's per-env definitions (reward, account, observation, ends): compiled for one env,
                   in numpy for rows of ``N`` envs; the step's program
``ops``            the info's two evaluations: one env (numpy scalars), ``N`` envs (rows)
``observation``    the observation and its inverse (:func:`~.observation.state_from_observation`)
``reward``         :class:`~.reward.RewardConfig` and :func:`~.reward.reward` (the ``-v0`` reward's terms)
``account``        the aligned reward (spec §11, the ``-v1`` ids): the charge, the potential, the settlement
``step``           the usable band, the terminations, the info of a step and an episode's optimality gap
``episode``        an episode's set-up: the plant spread, ``reset`` options, argument checks
``config``         :class:`~.config.EnvConfig`, the arguments both shells share
=================  =====================================================================================

Data flows one way: physics (``params``, ``dynamics``, ``integrators``, ``simulate``) -> tasks -> the
LP limit (:mod:`crane_env.limit`) -> ``core`` -> the shells (:mod:`crane_env.env`,
:mod:`crane_env.vector_env`) -> ``agents``. Nothing here imports a shell. (This package's ``__init__``
imports nothing, so that :mod:`crane_env.sensors` can read the layout without a circle.)
"""
