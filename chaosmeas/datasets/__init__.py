"""Data the project makes for itself: the reference systems (Hénon, Lorenz, ...) and the
labelled synthetic set of ``data_synthetic/``."""
