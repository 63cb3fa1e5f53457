"""Read the HDF5 files of the pellicle program into xarray Datasets.

    pip install -e python          # from the repository root (make venv does it)

    import pellicle
    shape = pellicle.open_shape("paths/default-right.h5")      # relax
    shape.samples.tau.plot()                                   # tau over v
    x = pellicle.surface(shape)                                # [v, u, xyz]
    bent = pellicle.open_shape("paths/surface-bent.h5").around  # n_u scenes: r(v, u), ...
    band = pellicle.open_path("paths/default.h5")              # neb
    band.path.energy.plot(x="arclength"); pellicle.profile(band).plot()
    saddle = band.images[band.saddle.attrs["image"]]           # a Shape
    branches = pellicle.open_branch("paths/default-branch.h5").branches   # continue
    table = pellicle.open_sweep("delta-T/summary.h5").to_dataframe()      # sweep (pandas)

Units are the model's: lengths in the scene's length unit (that of R0 and L0),
angles in rad, energies in modulus × length (the moduli's unit times the length
unit), energy densities in energy/length², curvatures in 1/length, times in s;
every variable carries the `units` and `description` of its dataset. A file of
another kind (the root attribute `format`) is refused with a ValueError naming
the file.
"""
from .files import (
    Around,
    Branch,
    Continuation,
    Convergence,
    Network,
    Shape,
    TransitionPath,
    open_branch,
    open_convergence,
    open_network,
    open_path,
    open_shape,
    open_sweep,
    profile,
    surface,
)

__all__ = [
    "Around", "Branch", "Continuation", "Convergence", "Network", "Shape", "TransitionPath",
    "open_branch", "open_convergence", "open_network", "open_path", "open_shape",
    "open_sweep", "profile", "surface",
]
