"""The two unit systems a data book may be written in, and numbers with their unit.

A number in a data book is plain (in the file's ``units``) or a string ``"<number>
<unit>"`` whose unit must belong to the file's system: a file in US customary units
that gives one mass in kg is refused (one system per file), not converted silently.
Everything is converted to SI on reading; the loop's numbers (``mu_alpha``, ``mu_c``,
``T_c phi(x_g) phi'(x_s) / M``, in 1/s^2) do not depend on the system.
"""

from lvstab.errors import InputError

#: per system, per dimension: the unit's names and its factor to SI
SYSTEMS = {
    "SI": {"mass": (("kg",), 1.0), "length": (("m",), 1.0), "force": (("N",), 1.0),
           "inertia": (("kg*m^2", "kg m^2"), 1.0), "slope": (("rad/m", "1/m"), 1.0),
           "pressure": (("Pa",), 1.0), "speed": (("m/s",), 1.0),
           "acceleration": (("m/s^2",), 1.0)},
    "US": {"mass": (("slug",), 14.593902937206364), "length": (("ft",), 0.3048),
           "force": (("lbf", "lb"), 4.4482216152605),
           "inertia": (("slug*ft^2", "slug ft^2"), 14.593902937206364 * 0.3048**2),
           "slope": (("rad/ft", "1/ft"), 1 / 0.3048),
           "pressure": (("lbf/ft^2", "psf"), 4.4482216152605 / 0.3048**2),
           "speed": (("ft/s",), 0.3048), "acceleration": (("ft/s^2",), 0.3048)},
}
#: dimensionless or the same in both systems (rad/s, 1/s^2, s)
FIXED = {"1/s^2", "rad/s", "s", "-"}


def to_si(value, dimension: str, system: str, field: str) -> float:
    """``value`` (a number in ``system``, or ``"<number> <unit>"``) in SI units.

    ``dimension``: a key of :data:`SYSTEMS`' systems, or one of :data:`FIXED`.
    Raises ``InputError`` naming ``field`` for a unit of the other system or none known.
    """
    if isinstance(value, bool):
        raise InputError(f"{field}: expected a number, got {value!r}")
    if isinstance(value, int | float):
        return float(value) * (1.0 if dimension in FIXED else SYSTEMS[system][dimension][1])
    if not isinstance(value, str):
        raise InputError(f"{field}: expected a number or '<number> <unit>', got {value!r}")
    number, _, unit = value.strip().partition(" ")
    try:
        x = float(number)
    except ValueError:
        raise InputError(f"{field}: expected '<number> <unit>', got {value!r}") from None
    unit = unit.strip()
    if not unit:  # YAML 1.1 reads 2.43e6 as text: a plain number in the file's units
        return to_si(x, dimension, system, field)
    if dimension in FIXED:
        if unit != dimension:
            raise InputError(f"{field}: expected {dimension}, got {value!r}")
        return x
    names, factor = SYSTEMS[system][dimension]
    if unit in names:
        return x * factor
    other = next(s for s in SYSTEMS if s != system)
    if unit in SYSTEMS[other][dimension][0]:
        raise InputError(f"{field}: {value!r} is in {other} units but the file's units are "
                         f"{system} ({names[0]}): one system per file")
    raise InputError(f"{field}: unknown unit {unit!r} for a {dimension}; expected "
                     f"{' or '.join(names)}")
