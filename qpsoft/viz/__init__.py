"""3D replays of simulated runs in the browser (``qpsoft view``).

:mod:`.replay` re-runs one System S trial of a Table II result folder and records the plant's truth
per control cycle; :mod:`.replay_aerial` does the same for a System A cube run. :mod:`.scene` turns a
recording into a meshcat scene with an animation, :mod:`.page` writes it as one standalone HTML page
(the scene, a time slider, the error curves), and :mod:`.cli` is the ``view`` command.
"""
