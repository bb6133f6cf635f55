"""Post-processing of run results: error bars of correlated time series (:mod:`.blocking`)."""
