"""What to run: scenario files, trajectories and the bounds a run must meet.

* :mod:`~trackctl.scenario.schema`: the scenario file, typed and validated once (``load_scenario``);
* :mod:`~trackctl.scenario.build`: the scenario's plant compiled (``build_robot``);
* :mod:`~trackctl.scenario.trajectory`, :mod:`~trackctl.scenario.sinesweep`: joint-space references;
* :mod:`~trackctl.scenario.cartesian`: end-effector paths (9.6); :mod:`~trackctl.scenario.rotation`:
  quaternion arithmetic; :mod:`~trackctl.scenario.ik`: the trajectory conversion of 9.6.1;
  :mod:`~trackctl.scenario.reference`: the reference on the control grid, in blocks of ticks;
* :mod:`~trackctl.scenario.expect`: ``expect:`` bounds on the metrics.

Imports: :mod:`trackctl.sim.loop` (drives, robots, disturbances), :mod:`trackctl.models`,
:mod:`trackctl.chapter.lyapunov` (its ``analysis:`` section); never a controller.
"""
