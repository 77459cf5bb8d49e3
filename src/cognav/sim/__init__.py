"""The embedded ObjectNav simulator: rendering, kinematics, geodesics, measures, episodes.

Start with :class:`cognav.sim.env.Simulator`; episodes come from
:func:`cognav.sim.episodes.sample_episodes` or :func:`cognav.sim.episodes.read_episodes`.
"""
