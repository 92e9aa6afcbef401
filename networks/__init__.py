"""networks of mlmp-brian (installed as mlmp_brian.networks)."""
