"""The result certificate: checks of a run's final state that do not trust the solver."""
