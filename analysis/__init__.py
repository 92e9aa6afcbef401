"""analysis of mlmp-brian (installed as mlmp_brian.analysis)."""
