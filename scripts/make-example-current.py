#!/usr/bin/env python3
"""Writes data/currents/zhoushan-tidal.nc: a SYNTHETIC tidal-like surface current over the
Zhoushan chart (maps/coast/zhoushan-1000m.txt), as a NetCDF-4 file laid out like an
ocean-model product (CMEMS-style names: uo/vo on time x depth x lat x lon, CF attributes,
_FillValue over land).

It is not a model or an observation. The field is an M2-like tide (period 12.42 h) flowing
toward the south-east (135 deg) on the flood and back on the ebb, strongest down the middle of
the archipelago, with a weaker cross-channel part:

    A(lon)      = 0.6 + 0.9 exp(-((lon - 122.15) / 0.12)^2)              m/s
    phase(t)    = cos(2 pi t / 12.42 h)
    along       = A(lon) phase(t)                    toward 135 deg (SE)
    cross       = 0.25 sin(pi (lat - 29.75) / 0.5) phase(t)   toward 45 deg (NE)
    u (east)    = along sin(135 deg) + cross sin(45 deg)
    v (north)   = along cos(135 deg) + cross cos(45 deg)

on a 0.01 deg grid from 121.84 to 122.46 E and 29.74 to 30.26 N, at t = 0, 2, ..., 12 h.
Grid points that fall in a land cell of the chart are _FillValue. The test
`current_file::the_shipped_example_field_is_its_formula` checks ipd3qn's reading of this file
against the formula above.

Run it with a Python that has netCDF4 and numpy (outside the repository's own venv):
    python scripts/make-example-current.py
"""
import math
import pathlib

import netCDF4
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
CHART = ROOT / "maps/coast/zhoushan-1000m.txt"
OUT = ROOT / "data/currents/zhoushan-tidal.nc"
FILL = -9999.0
R = 6371008.8
LON0, LAT0, LON1, LAT1 = 121.85, 29.75, 122.45, 30.25
CELL = 1000.0


def field(lon, lat, t_h):
    a = 0.6 + 0.9 * np.exp(-(((lon - 122.15) / 0.12) ** 2))
    phase = math.cos(2.0 * math.pi * t_h / 12.42)
    along = a * phase
    cross = 0.25 * np.sin(math.pi * (lat - 29.75) / 0.5) * phase
    s = math.sqrt(0.5)
    u = along * s + cross * s
    v = -along * s + cross * s
    return u, v


def land_mask(lons, lats):
    rows = [l.rstrip("\n") for l in CHART.read_text().splitlines() if not l.startswith(";")]
    lat_mid = 0.5 * (LAT0 + LAT1)
    mx = R * math.cos(math.radians(lat_mid)) * math.pi / 180.0
    my = R * math.pi / 180.0
    mask = np.zeros((len(lats), len(lons)), dtype=bool)
    for i, lat in enumerate(lats):
        for j, lon in enumerate(lons):
            col = math.floor((lon - LON0) * mx / CELL)
            row = math.floor((LAT1 - lat) * my / CELL)
            if 0 <= row < len(rows) and 0 <= col < len(rows[row]):
                mask[i, j] = rows[row][col] == "#"
    return mask


def main():
    lons = np.round(np.arange(121.84, 122.4601, 0.01), 2)
    lats = np.round(np.arange(29.74, 30.2601, 0.01), 2)
    times = np.arange(0.0, 12.01, 2.0)
    mask = land_mask(lons, lats)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with netCDF4.Dataset(OUT, "w", format="NETCDF4") as nc:
        nc.title = "SYNTHETIC tidal-like surface current over the Zhoushan chart (not a model or an observation)"
        nc.Conventions = "CF-1.8"
        nc.source = "scripts/make-example-current.py (ipd3qn); formula in its docstring"
        nc.createDimension("time", len(times))
        nc.createDimension("depth", 1)
        nc.createDimension("latitude", len(lats))
        nc.createDimension("longitude", len(lons))
        t = nc.createVariable("time", "f8", ("time",))
        t.units = "hours since 2020-01-01 00:00:00"
        t.standard_name = "time"
        t[:] = times
        d = nc.createVariable("depth", "f4", ("depth",))
        d.units = "m"
        d.positive = "down"
        d.standard_name = "depth"
        d[:] = [0.494]
        la = nc.createVariable("latitude", "f8", ("latitude",))
        la.units = "degrees_north"
        la.standard_name = "latitude"
        la[:] = lats
        lo = nc.createVariable("longitude", "f8", ("longitude",))
        lo.units = "degrees_east"
        lo.standard_name = "longitude"
        lo[:] = lons
        for name, std, k in [("uo", "eastward_sea_water_velocity", 0), ("vo", "northward_sea_water_velocity", 1)]:
            var = nc.createVariable(name, "f4", ("time", "depth", "latitude", "longitude"), fill_value=FILL, zlib=True)
            var.units = "m s-1"
            var.standard_name = std
            data = np.empty((len(times), 1, len(lats), len(lons)), dtype=np.float32)
            lon2, lat2 = np.meshgrid(lons, lats)
            for n, th in enumerate(times):
                data[n, 0] = field(lon2, lat2, th)[k]
            data[:, 0][:, mask] = FILL
            var[:] = data


if __name__ == "__main__":
    main()
