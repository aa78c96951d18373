"""Offline tools over recorded bags, through the nodes' own estimator objects.

``replay`` (the message stream through the estimators), ``protocol`` (the
parameters a run starts from), ``bag_io`` and ``cdr`` (reading and writing
bags), ``metrics`` and ``plots``; the CLIs ``evaluate``, ``estimate``,
``play_bag``; ``fleet`` (bags on a Dask cluster). No module here imports
rclpy except ``play_bag``.
"""
