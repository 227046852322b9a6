"""Pure-Python helpers of the data types: ``to_pandas()`` on the tables, ``stations_to_pandas()`` on the
discharge report. pandas is imported only when one of them is called (it is optional); the arrays come from the
C++ objects' numpy views (the DataFrame constructor copies them)."""
import numpy as _np

from . import _rivermetry as _rm


def _pandas():
    try:
        import pandas
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise ImportError(
            "to_pandas() needs pandas, which is not installed (Debian: apt install python3-pandas; "
            "pip: pip install pandas); the data are available without it as numpy arrays") from e
    return pandas


def _frame(columns):
    return _pandas().DataFrame(columns)


def table_to_pandas(table):
    """A Table / Velocities / TrackPoints as a pandas DataFrame, columns in file order (numbers float64,
    track_id/frame as int64 when every value is an integer, text as object)."""
    cols = {}
    for name in table.columns:
        v = table[name]
        if isinstance(v, _np.ndarray) and name in ("track_id", "frame", "points", "points_georef", "col", "row") \
                and v.size and _np.all(_np.isfinite(v)) and _np.all(v == _np.round(v)):
            v = v.astype(_np.int64)
        cols[name] = v
    return _frame(cols)


def gcps_to_pandas(gcps):
    """GCPs as a DataFrame: id, X, Y, Z (m), sigma_xy_m, sigma_z_m (m), check."""
    xyz = gcps.xyz
    return _frame({"id": gcps.ids, "X": xyz[:, 0], "Y": xyz[:, 1], "Z": xyz[:, 2], "sigma_xy_m": gcps.sigma_xy_m,
                   "sigma_z_m": gcps.sigma_z_m, "check": gcps.check})


def observations_to_pandas(obs):
    """Image observations as a DataFrame: image, id, x, y (px, centre of the top-left pixel = (0, 0))."""
    px = obs.pixels
    return _frame({"image": obs.images, "id": obs.ids, "x": px[:, 0], "y": px[:, 1]})


def tracks_to_pandas(tracks):
    """Surface tracks as a DataFrame: x, y (E, N in m), vx_m_s, vy_m_s (m/s)."""
    p, v = tracks.position, tracks.velocity
    return _frame({"x": p[:, 0], "y": p[:, 1], "vx_m_s": v[:, 0], "vy_m_s": v[:, 1]})


def profile_to_pandas(section):
    """A profile section as a DataFrame: station_m, x, y, z (m)[, segment]."""
    xyz = section.xyz
    cols = {"station_m": section.station_m, "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}
    if len(section.segment):
        cols["segment"] = section.segment
    return _frame(cols)


def cloud_to_pandas(cloud):
    """A point cloud as a DataFrame: x, y, z (m)[, red, green, blue][, nx, ny, nz][, class], then the scalars."""
    xyz = cloud.xyz
    cols = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}
    if cloud.has_rgb():
        rgb = cloud.rgb
        cols.update(red=rgb[:, 0], green=rgb[:, 1], blue=rgb[:, 2])
    if cloud.has_normals():
        n = cloud.normals
        cols.update(nx=n[:, 0], ny=n[:, 1], nz=n[:, 2])
    if cloud.has_classification():
        cols["class"] = cloud.classification
    cols.update(cloud.scalars)
    return _frame(cols)


def stations_to_pandas(report):
    """The discharge report's stations (verticals, left to right) as a DataFrame: station_m, x, y (E, N in m),
    bed_elevation_m, depth_m, width_m, area_m2, track_count, velocities (m/s), coefficient, discharge_m3s,
    discharge_share, is_edge, measured, flag."""
    s = report.stations
    cols = {}
    for name, v in s.items():
        if name == "point_in_world":
            cols["x"], cols["y"] = v[:, 0], v[:, 1]
        else:
            cols[name] = v
    order = ["station_m", "x", "y"] + [k for k in cols if k not in ("station_m", "x", "y")]
    return _frame({k: cols[k] for k in order})


_rm.Table.to_pandas = table_to_pandas
_rm.Gcps.to_pandas = gcps_to_pandas
_rm.ImageObservations.to_pandas = observations_to_pandas
_rm.SurfaceTracks.to_pandas = tracks_to_pandas
_rm.ProfileSection.to_pandas = profile_to_pandas
_rm.PointCloud.to_pandas = cloud_to_pandas
_rm.DischargeReport.stations_to_pandas = stations_to_pandas
