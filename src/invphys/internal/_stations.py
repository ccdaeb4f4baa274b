"""The variable maps of the station formats: file column → invphys quantity name.

One table per format, used by its reader (:mod:`invphys.io`) and by the run-file schema
(:mod:`invphys.config`), which fills a station log's default driver columns from it.
"""

from __future__ import annotations

__all__ = [
    "BSRN_COLUMNS",
    "FLUX_DRIVER_COLUMNS",
    "FLUX_FORMATS",
    "FLUX_OPTIONAL",
    "FLUX_VARIABLES",
    "SURFRAD_COLUMNS",
]

#: Mapping of SURFRAD file columns to invphys column names (see the module docstring).
SURFRAD_COLUMNS: dict[str, str] = {
    "zen": "solar_zenith",
    "dw_solar": "shortwave_down",
    "uw_solar": "shortwave_up",
    "direct_n": "shortwave_direct_normal",
    "diffuse": "shortwave_diffuse",
    "dw_ir": "longwave_down",
    "uw_ir": "longwave_up",
    "temp": "air_temperature",
    "rh": "relative_humidity",
    "windspd": "wind_speed",
    "winddir": "wind_direction",
    "pressure": "pressure",
    "netsolar": "net_shortwave",
    "netir": "net_longwave",
    "totalnet": "net_radiation",
}

#: File column (extract CSV, pvlib's :func:`~pvlib.iotools.read_bsrn` name or the BSRN
#: abbreviation) → invphys column name (see the module docstring).
BSRN_COLUMNS: dict[str, str] = {
    "ghi": "shortwave_down",
    "swu": "shortwave_up",
    "gri": "shortwave_up",
    "dni": "shortwave_direct_normal",
    "dhi": "shortwave_diffuse",
    "lwd": "longwave_down",
    "lwu": "longwave_up",
    "temp_air": "air_temperature",
    "relative_humidity": "relative_humidity",
    "pressure": "pressure",
    "SWD": "shortwave_down",
    "SWU": "shortwave_up",
    "DIR": "shortwave_direct_normal",
    "DIF": "shortwave_diffuse",
    "LWD": "longwave_down",
    "LWU": "longwave_up",
    "T2": "air_temperature",
    "RH": "relative_humidity",
    "PoPoPoPo": "pressure",
}

#: The flux-network log formats (AmeriFlux BASE, FLUXNET2015/ONEFlux half-hourly files).
FLUX_FORMATS = ("ameriflux", "fluxnet")

#: FP-Standard variable of the flux-network formats (AmeriFlux BASE, FLUXNET) → (invphys
#: quantity, the unit the standard writes it in); see :mod:`invphys.io._flux`.
FLUX_VARIABLES: dict[str, tuple[str, str]] = {
    "TA": ("air_temperature", "degC"),
    "RH": ("relative_humidity", "%"),
    "PA": ("pressure", "kPa"),
    "WS": ("wind_speed", "m/s"),
    "WD": ("wind_direction", "deg"),
    "SW_IN": ("shortwave_down", "W/m2"),
    "SW_OUT": ("shortwave_up", "W/m2"),
    "LW_IN": ("longwave_down", "W/m2"),
    "LW_OUT": ("longwave_up", "W/m2"),
    "SW_DIF": ("shortwave_diffuse", "W/m2"),
    "T_CANOPY": ("surface_temperature", "degC"),
    "H": ("sensible_heat_flux", "W/m2"),
    "LE": ("latent_heat_flux", "W/m2"),
    "G": ("ground_heat_flux", "W/m2"),
    "NETRAD": ("net_radiation", "W/m2"),
}

#: The drivers a flux-network log maps when its ``columns`` are left out, by variable.
FLUX_DRIVER_COLUMNS: dict[str, str] = {
    "air_temperature": "TA",
    "relative_humidity": "RH",
    "pressure": "PA",
    "wind_speed": "WS",
    "shortwave_down": "SW_IN",
    "longwave_down": "LW_IN",
}

#: Default drivers a flux-network file may lack (pressure: then the standard atmosphere's).
FLUX_OPTIONAL = ("pressure",)
