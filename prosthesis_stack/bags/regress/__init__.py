"""``prosthesis regress GOLDEN``: replay a golden bag's inputs through a fresh lockstep graph and compare outputs.

Modules, one concept each: :mod:`.tolerances` (the rules), :mod:`.bagdata` (reading bags), :mod:`.scenario`
(what the golden ran), :mod:`.compare` (topic by topic), :mod:`.run` (the fresh run), :mod:`.report` (text and
JSON), :mod:`.cli`; ``--set`` overrides are parsed by :mod:`prosthesis_stack.overrides`.

Usage::

    prosthesis regress GOLDEN [--tolerance-file F] [--report out.json] [--namespace /finger]
                              [--set node.param=value ...] [--params-file F ...] [--until T] [--keep DIR]

1. Reads GOLDEN (a rosbag2 bag, e.g. made by ``python -m prosthesis_stack.bags.golden``). Its inputs are the
   ``<ns>/grasp/command`` messages: each one's bag time (in a lockstep bag: the step it was sent in) becomes a
   scenario command ``(t - t_0, force)``; the duration is the last ``/clock`` (or, without ``/clock``, the last
   stamp) minus t_0. ``--until T`` runs and compares only the first T seconds.
2. Runs that scenario through a fresh lockstep graph (``run_scenario(GraphSpec(record=tmp), scenario)``, one
   finger in the golden's namespace, shipped parameters + ``--params-file`` + the overrides the golden was
   recorded with (metadata ``custom_data``) + ``--set`` overrides, the last winning) and records it.
3. Compares each output topic and field of the tolerance table: numeric fields sample by sample, aligned by
   ``header.stamp``; event topics (``grasp/state``, ``brake/command``, ``motor/enable``) as the sequence of
   their values with the times of the changes. A golden sample with no fresh sample at its stamp fails.

Exit status: 0 every check passed, 1 some check failed, 2 the golden bag (or the tolerance file, an override,
the fresh run) is unusable: one line on stderr says why.

Tolerance file (YAML or JSON, same structure)::

    version: 1
    replace_defaults: false          # true: only the topics below are checked
    topics:                          # topic relative to the namespace (or absolute)
      fingertip/wrench:
        wrench.force.z: {abs: 0.5}   # |fresh - golden| <= abs + rel * |golden|
      joint_states:
        position: {abs: 0.01}        # arrays: every element (reported by joint name)
        velocity: {abs: 0.5, rel: 0.05}
      grasp/state:
        data: {sequence: true, time: 0.005}  # same sequence of values, each change within `time` seconds
      motor/load: null               # null (or {ignore: true}): do not check this topic (or field)

A file's entries are merged into :data:`DEFAULT_TOLERANCES` field by field (an entry replaces the default
rule of that field). Keys of a rule: ``abs``, ``rel`` (>= 0), ``exact`` (true: values must be equal),
``sequence`` (true) with ``time`` [s], ``ignore``.

Report (``--report out.json``)::

    {"format": "prosthesis-regress/1", "result": "PASS"|"FAIL", "golden": path, "namespace": "/finger",
     "scenario": {"duration": s, "commands": [[t, force], ...]}, "overrides": {node: {param: value}},
     "fresh": {"bag": path|null, "wall_time": s, "steps": n},
     "checks": [{"topic", "field", "rule", "tolerance", "status": "PASS"|"FAIL"|"SKIP", "samples", "missing",
                 "violations", "max_error", "at" (stamp [s] of max_error), "element", "golden", "fresh",
                 "first_violation" (stamp [s] or null), "detail"}, ...],
     "failed": ["topic field", ...]}

Sequence checks give ``golden``/``fresh`` as ``[[t, value], ...]`` lists and ``max_error`` as the largest change
time difference [s]; when the sequences differ, ``detail`` names the first difference.
"""
