"""Pure numerics of ShaftLab.

Nothing under this package imports web, database or task-queue code.  Inputs are
typed (dataclasses), outputs are typed results, and every quantity is SI inside.
Fitters' units appear only at the edges, through :mod:`app.physics.units`.
"""
