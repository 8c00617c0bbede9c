"""Input and output at the edges: data files with units in their field names, ParaView
snapshots, and the calibrated set for other DEM engines.

Public API
----------
read_toml, read_long_csv, read_csv_columns, write_pile_csv
    TOML and CSV readers (finite numbers, units in names); the final pile as CSV.
VtkSeries, write_particles, write_walls, read_pvd
    ParaView snapshots (.vtu via meshio and a .pvd series) of a simulation or experiment.
CalibratedSet, ExportError
    The calibrated materials and pairs: from a campaign folder or JSON, written for
    LIGGGHTS, Yade, EDEM (CSV) or JSON (docs/export.md).
Display, QUANTITIES, field_name, record_value
    Labels and display units of the derived material quantities.

Names are imported on first use: the readers sit below every other layer, the writers
read the objects of later ones (a simulation, a calibrated set).
"""

from demcal.lazy import lazy_exports

_EXPORTS = {
    "read_toml": "tables", "read_long_csv": "tables", "read_csv_columns": "tables",
    "write_pile_csv": "tables",
    "VtkSeries": "vtk", "write_particles": "vtk", "write_walls": "vtk", "read_pvd": "vtk",
    "CalibratedSet": "export", "ExportError": "export",
    "Display": "display", "QUANTITIES": "display", "field_name": "display",
    "record_value": "display",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
