"""The structure as a stick-model table (docs/vehicle-format.md, "Stick model"): rows of
``EI``, mass per length and radius from station to station, given in the vehicle file
or in a CSV / YAML file beside it, read as the ``segments`` they describe.
"""

from itertools import pairwise
from pathlib import Path

from pydantic import Field, model_validator

from lvstab.errors import InputError
from lvstab.schema import Strict, read_yaml


class StickRow(Strict):
    """One section of a stick model: from ``station`` (m from the nose) to the next
    row's (the last to the stick's ``length``), uniform."""

    station: float = Field(ge=0)
    EI: float = Field(gt=0)  # N m^2
    mass_per_length: float = Field(gt=0)  # kg/m
    radius: float = Field(gt=0)  # m: the aerodynamic radius, and rhoI = rhoA r^2 / 2
    I2_over_A: float | None = Field(None, gt=0)  # m^2; None: a thin shell's r^2 / 2
    elements: int = Field(2, ge=1)
    propellant_fraction: float = Field(0.0, ge=0, lt=1)
    name: str | None = None  # None: "station <station>"


class StickSpec(Strict):
    """The structure as a stick-model table (a second way to give ``segments``): the
    rows (or a CSV / YAML file of them, ``table``, read relative to the vehicle file)
    and the tail station ``length``."""

    length: float = Field(gt=0)
    rows: list[StickRow] = Field(min_length=1)

    @model_validator(mode="after")
    def _stations_increase(self) -> "StickSpec":
        x = [r.station for r in self.rows] + [self.length]
        if x[0] != 0:
            raise ValueError(f"rows: the first station must be 0 (the nose), got {x[0]:g}")
        for a, b in pairwise(x):
            if not b > a:
                raise ValueError(f"rows: stations must increase to length "
                                 f"{self.length:g}; {b:g} follows {a:g}")
        return self

    def segments(self) -> list[dict]:
        """The rows as ``segments`` entries: ``E_over_rho = EI / (rhoA I2/A)``."""
        ends = [r.station for r in self.rows[1:]] + [self.length]
        out = []
        for row, end in zip(self.rows, ends, strict=True):
            inertia = row.I2_over_A if row.I2_over_A is not None else row.radius**2 / 2
            out.append({"name": row.name or f"station {row.station:g}",
                        "length": end - row.station, "elements": row.elements,
                        "E_over_rho": row.EI / (row.mass_per_length * inertia),
                        "I2_over_A": inertia, "mass_per_length": row.mass_per_length,
                        "radius": row.radius, "propellant_fraction": row.propellant_fraction})
        return out


def stick_table(stick: dict, folder: Path) -> dict:
    """A stick block's ``table`` (CSV with a header row, or YAML: a list of rows; read
    relative to the vehicle file) as its ``rows``."""
    stick = dict(stick)
    if "rows" in stick:
        raise InputError("stick: give rows or a table file, not both")
    where = folder / str(stick.pop("table"))
    if not where.is_file():
        raise InputError(f"stick.table: no such file {where}")
    if where.suffix.lower() == ".csv":
        import csv

        with open(where, newline="") as handle:
            rows = [{k.strip(): v.strip() for k, v in row.items() if v is not None and v.strip()}
                    for row in csv.DictReader(handle)]
    else:
        rows = read_yaml(where)
        if not isinstance(rows, list):
            raise InputError(f"stick.table: {where} must hold a list of rows")
    return {**stick, "rows": rows}
