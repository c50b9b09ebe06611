"""Local NED metres and geodetic coordinates around a home point (flat-earth, as PX4's SITL).

Good to millimetres within a few kilometres of home, which is all a SITL flight covers.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_371_000.0


@dataclass(frozen=True)
class Home:
    """Geodetic origin of the local NED frame: latitude and longitude in degrees, altitude in m (AMSL)."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0


def ned_to_geodetic(x_m: float, y_m: float, z_m: float, home: Home) -> tuple[float, float, float]:
    """(latitude deg, longitude deg, altitude m AMSL) of a local NED point."""
    lat = home.lat_deg + math.degrees(x_m / EARTH_RADIUS_M)
    lon = home.lon_deg + math.degrees(y_m / (EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))))
    return lat, lon, home.alt_m - z_m


def geodetic_to_ned(lat_deg: float, lon_deg: float, alt_m: float, home: Home) -> tuple[float, float, float]:
    """Local NED point (m) of a geodetic position (inverse of ``ned_to_geodetic``)."""
    x = math.radians(lat_deg - home.lat_deg) * EARTH_RADIUS_M
    y = math.radians(lon_deg - home.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))
    return x, y, home.alt_m - alt_m


def parse_home(text: str) -> Home:
    """A ``Home`` from ``LAT,LON,ALT`` (degrees, degrees, m AMSL), as the ``--home`` flags take it."""
    parts = text.split(",")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"home must be LAT,LON,ALT (degrees, degrees, m), got {text!r}") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt)):
        raise ValueError(f"home latitude must lie in -90..90 deg, longitude in -180..180 deg and "
                         f"the altitude be finite, got {text!r}")
    return Home(lat, lon, alt)


def home_argument(text: str) -> Home:
    """``parse_home`` for an argparse ``type=``: its message becomes the flag's error."""
    try:
        return parse_home(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
