"""Experiments as library functions: what ``mlmp walk``, ``mlmp stand`` and
``mlmp joint-program`` run, called the same way by the command line, the sweep's
tasks and the tests."""
