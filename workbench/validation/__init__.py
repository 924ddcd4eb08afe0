"""Cross-checks against simulators the workbench did not write.

* `trajectory`: workbench plans as rotorpy trajectory objects (no rotorpy import needed).
* `rotorpy_backend`: the follower flown by rotorpy, a flight stage for the mission loop
  (needs the optional ``rotorpy`` extra; imported only when used), passed to
  `workbench.mission.run_missions` as ``flight=rotorpy_flight()``.

`workbench.validate` compares the native and the rotorpy flights seed by seed.
"""
