"""dirax.audio (ch. 4): the fitting half; the synth half comes from p-audiocore."""
