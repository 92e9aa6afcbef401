"""robot of mlmp-brian (installed as mlmp_brian.robot)."""
