"""Applications on top of the compiler: metrics now; fitting, restarts and baselines later."""
