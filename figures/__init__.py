"""figures of mlmp-brian (installed as mlmp_brian.figures)."""
