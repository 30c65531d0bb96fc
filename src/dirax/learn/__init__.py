"""Learning from program traces (spec ch. 6): whitening (`whiten`), and the networks,
training and `dirax learn` built on `dx.trace` (`dx.trace` (`features`))."""
