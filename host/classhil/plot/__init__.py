"""PNG figures of a run, of the kinds in the paper's Figures 3-13."""
