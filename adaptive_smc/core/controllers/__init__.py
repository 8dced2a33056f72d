"""Controllers: one interface, ``update(t, state, reference) -> ControlOutput``.

See :mod:`.interface`.

* :mod:`.rbf` — Gaussian RBF network of Eq. (20)–(22).
* :mod:`.adaptation` — update law Eq. (24) with robust modifications.
* :mod:`.asmc` — the sliding-mode controller, formulations ``paper`` and ``cascaded``,
  adaptive (ASMC) or not (flight cases 1–2).
* :mod:`.thrust_vector` — desired acceleration → collective thrust and attitude reference
  (shared by the cascaded ASMC and the PID).
* :mod:`.attitude_rate` — PX4-style attitude and body-rate loops (torques in N·m).
* :mod:`.cascaded_pid` — PX4-style cascaded PID baseline (position → velocity → attitude →
  rates).
"""
