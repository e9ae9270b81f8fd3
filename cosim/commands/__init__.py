"""The ``cosim`` commands, one module per group: argparse and printing only; the work is
in :mod:`cosim.api`."""

from . import fit, fmus, run, studies

#: the groups in the order ``cosim --help`` lists their commands
GROUPS = (fit, run, fmus, studies)
