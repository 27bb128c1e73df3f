"""Experiments: reproductions of the source's chapter 2 and chapter 4 studies.

Command line: ``python -m experiments SUBCOMMAND`` (see :mod:`experiments.__main__`);
``python -m experiments run SCENE.toml [--set KEY=VALUE ...] [--json OUT]``
runs one scene offline (:mod:`experiments.run_scene`).
"""
