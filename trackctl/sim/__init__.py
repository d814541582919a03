"""The simulated plant and the loop that steps it.

* :mod:`~trackctl.sim.drive`: the chapter's DC motor (9.1.1) as MuJoCo's ``<dcmotor>``, and the one
  conversion from a joint torque to a drive's command;
* :mod:`~trackctl.sim.robot`: model definitions and the compiled robot;
* :mod:`~trackctl.sim.plant`: read-only queries on a compiled plant (M(q), J_eff, friction);
* :mod:`~trackctl.sim.dynamics`, :mod:`~trackctl.sim.taskspace`: a controller's model of the arm
  (D, h, G, F of 9.5) and the end effector's task-space quantities (9.6), computed by MuJoCo;
* :mod:`~trackctl.sim.hooks`, :mod:`~trackctl.sim.disturbance`: what acts on the loop besides the
  controller (torques, sensors, delays, monitors), as small declared base classes;
* :mod:`~trackctl.sim.arena`: row logging straight from MjData's memory;
* :mod:`~trackctl.sim.poses`: site poses over many rows (from logged body poses, or X = kin(q) of a path);
* :mod:`~trackctl.sim.loop`: the loop itself (one tick body).

Imports: :mod:`trackctl.errors`, :mod:`trackctl.config`, :mod:`trackctl.chapter.design`. Only
:mod:`~trackctl.sim.loop` goes further: it imports the controller contract (:mod:`trackctl.controller`)
and the reference preparation (:mod:`trackctl.scenario.reference`). Nothing here imports outputs,
sweeps, controllers or the CLI.
"""
