"""kitpipe.planners: the planner plug-in interface and kitpipe's built-in planners.

:mod:`kitpipe.planners.request` (``PlanRequest``, the ``Planner`` protocol) and
:mod:`kitpipe.planners.results` (``Status``, ``PlannerOutput``, ``PlanResult``) are what
every planner imports; :mod:`kitpipe.planners.kitting` (the ``kitting`` planner, with
:mod:`kitpipe.planners.multi_robot`, its mode for several robots, and
:mod:`kitpipe.planners.schedule`, the durations and checks of joint schedules) and
:mod:`kitpipe.planners.assembly` (the assembly sequencers) are plug-ins like any third
party's, registered by ``"module:attribute"`` targets in the pipeline's registry.
"""
