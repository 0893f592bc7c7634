"""Studies built on the simulator: the claims of Section IV (:mod:`.claims`), the reproduction
(:mod:`.reproduce`), robustness campaigns (:mod:`.campaign`), the comparison with peers
(:mod:`.compare`) and the solver benchmarks (:mod:`.bench`, :mod:`.replay`)."""
