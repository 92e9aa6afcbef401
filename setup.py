"""Install mlmp-brian: ``pip install .`` (add ``[test]`` for the test tools).

The checkout keeps the design card's layout (``mlmp_brian/`` the library,
``networks/`` and ``robot/`` data, ``analysis/`` and ``figures/`` code); the
installed package maps them all under ``mlmp_brian`` so that everything a user
imports lives in one namespace::

    analysis/  -> mlmp_brian.analysis
    figures/   -> mlmp_brian.figures
    networks/  -> mlmp_brian.networks   (network and equation files, package data)
    robot/     -> mlmp_brian.robot      (the NAO model, package data)
"""
from setuptools import setup

GYMNASIUM = "gymnasium>=1.0,<2"

setup(
    name="mlmp-brian",
    version="0.1.0",
    description=("The multi-layered multi-pattern CPG of Nassour et al. (2014) in Brian2, "
                 "walking a simulated NAO in PyBullet"),
    long_description=open("README.md", encoding="utf-8").read(),
    long_description_content_type="text/markdown",
    python_requires=">=3.11,<3.13",
    packages=[
        "mlmp_brian",
        "mlmp_brian.commands",
        "mlmp_brian.experiments",
        "mlmp_brian.loop",
        "mlmp_brian.tune",
        "mlmp_brian.gym",
        "mlmp_brian.analysis",
        "mlmp_brian.figures",
        "mlmp_brian.networks",
        "mlmp_brian.robot",
    ],
    package_dir={
        "mlmp_brian": "mlmp_brian",
        "mlmp_brian.analysis": "analysis",
        "mlmp_brian.figures": "figures",
        "mlmp_brian.networks": "networks",
        "mlmp_brian.robot": "robot",
    },
    package_data={
        "mlmp_brian.networks": ["*.toml", "equations/*.eqs", "tables/*.toml", "sweeps/*.toml",
                                 "tunes/*.toml"],
        "mlmp_brian.robot": ["*.urdf", "*.json", "assets/*"],
    },
    install_requires=[
        "brian2>=2.9,<2.10",
        "pyparsing>=3.0,<3.3",      # brian2 2.9 parses with the names 3.3 deprecates (warnings)
        "numpy>=1.26,<2.4",
        "scipy>=1.11,<2",
        "matplotlib>=3.8,<4",
        "pybullet>=3.2.6,<3.3",
        "cython>=3.0,<4",
        "tqdm>=4.66,<5",
        "pandas>=2.1,<4",
        "pyarrow>=15,<30",
        "dask[distributed]>=2024.1,<2028",
        "bokeh>=3.1,<4",            # the Dask dashboard
        "imageio>=2.34,<3",
        "imageio-ffmpeg>=0.5,<1",
        "optuna>=4.2,<6",           # mlmp tune: studies in SQLite, CMA-ES and NSGA-II samplers
        "cmaes>=0.11,<1",           # Optuna's CmaEsSampler
    ],
    extras_require={
        "gym": [GYMNASIUM],                     # mlmp_brian.gym: the environment
        # the tests check the environment too (gymnasium's check_env in the default run)
        # pytest-xdist: the default run uses two processes (pytest.ini)
        "test": ["pytest>=8,<10", "pytest-xdist>=3.5,<4", "hypothesis>=6.100,<7", GYMNASIUM],
    },
    entry_points={"console_scripts": ["mlmp = mlmp_brian.cli:entry"]},
)
