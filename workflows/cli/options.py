"""What the commands share: option groups, value parsers, output helpers.

Nothing here imports the numerics: parsing an argument and printing ``--help`` stay
instant (each action imports what it computes with).
"""

import argparse
import math
from collections.abc import Sequence

from lvstab.errors import InputError

# fem.flight.definition.model_form.PRESET_NAMES
PRESETS = ("paper", "consistent-loads", "body-frame")
PARAMETER_NAMES = ("stiffness_scale", "normal_force_scale", "nose_drag_scale",
                   "friction_scale", "chamber_pressure")  # fem.flight.ascent.parameters.NAMES


MAX_SAMPLES = 10**8  # a campaign's samples (written in parts; the cluster sets the pace)
MAX_SURROGATE_SAMPLES = 10**7  # surrogate samples of one estimate (0.4 GB of inputs)


def bounded(low: int, high: int):
    """An argparse ``type``: an integer in ``low..high`` (else one line, exit 2)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text[:40]!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer from {low} to {high}, "
                                             f"got {value}")
        return value
    return parse


def printable(text: object, *, lines: bool = True) -> str:
    """``text`` for a terminal: control characters (escape sequences, carriage
    returns, bells; newlines too unless ``lines``) shown as escapes, never sent raw."""
    keep = "\n\t" if lines else ""
    return "".join(c if c.isprintable() or c in keep else repr(c)[1:-1] for c in str(text))


def print_json(data: object) -> None:
    """``data`` as strict JSON on stdout (:func:`lvstab.jsonout.dumps`: undefined numbers
    are ``null``); a value with no JSON form is written as ``null`` and named in one line
    on stderr, never a traceback after the work is done."""
    import sys

    from lvstab.jsonout import dumps

    text, dropped = dumps(data)
    print(text)
    if dropped:
        print(f"lvstab: written as null (no JSON form): {', '.join(dropped)}", file=sys.stderr)


def number(value: object, spec: str = ".4g") -> str:
    """A number for a command's text, or ``-`` where it does not exist (null, NaN)."""
    return format(value, spec) if value is not None and math.isfinite(value) else "-"


def parse_range(text: str, option: str = "--range") -> tuple[float, float]:
    """``"A:B"`` with finite ``A < B``."""
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise InputError(f"{option}: expected A:B with numbers A < B, got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InputError(f"{option}: expected A:B with numbers A < B, got {text!r}")
    return lo, hi


def parse_set(items: Sequence[str] | None, names: Sequence[str] | None, *,
              option: str = "--set", positive: bool = True) -> dict[str, float]:
    """``["NAME=VALUE", ...]`` for names among ``names`` (``None``: any): unknown names
    and bad values are one-line errors."""
    values: dict[str, float] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or (names is not None and name not in names):
            raise InputError(f"{option}: expected NAME=VALUE with NAME one of "
                             f"{', '.join(names or ['a vehicle path'])}, or a vehicle path "
                             f"such as flight/alpha0_deg, got {item!r}")
        try:
            value = float(text)
        except ValueError:
            raise InputError(f"{option} {name}: expected a number, got {text!r}") from None
        if not math.isfinite(value) or (positive and value <= 0):
            raise InputError(f"{option} {name}: expected a finite number"
                             f"{' > 0' if positive else ''}, got {text!r}")
        values[name] = value
    return values


def model_name(text: str) -> str:
    """``--model``: a preset name."""
    if text not in PRESETS:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(PRESETS)}, got {text!r}")
    return text


def json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON document")


def vehicle_options(p: argparse.ArgumentParser) -> None:
    """``--vehicle``, ``--set``, ``--model``, ``--json``: every vehicle command's."""
    p.add_argument("--vehicle", default=None, metavar="FILE",
                   help="vehicle YAML (docs/vehicle-format.md), or a built-in one: default "
                        "(the default), default-controlled, default-liquid (docs/control.md)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="uncertain parameter: " + ", ".join(PARAMETER_NAMES)
                        + " (chamber_pressure in Pa); or a vehicle field by path, e.g. "
                          "'segments/stage 2/E_over_rho=2.6e7', flight/alpha0_deg=2")
    p.add_argument("--model", metavar="NAME", type=model_name,
                   help="model form: " + ", ".join(PRESETS)
                        + " (docs/model.md); default: the vehicle file's own")
    json_option(p)


def cluster_options(p: argparse.ArgumentParser, *, dashboard: bool = False,
                    progress: bool = False, local: bool = True) -> None:
    """``--workers`` (``local``: a command that can start a local cluster),
    ``--scheduler``, ``--scheduler-file``, ``--security`` (and optionally
    ``--dashboard``, ``--no-progress``)."""
    if local:
        p.add_argument("--workers", type=int, default=2,  # checked against the CPUs
                       help="local dask workers (default 2; at most 2 per CPU)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing dask scheduler, e.g. tls://10.0.0.5:8786")
    p.add_argument("--scheduler-file", metavar="FILE.json",
                   help="the file an existing dask scheduler wrote (dask scheduler "
                        "--scheduler-file, dask-jobqueue, dask-mpi; docs/clusters.md)")
    p.add_argument("--security", metavar="FILE.yaml",
                   help="TLS credentials of that scheduler: tls_ca_file, tls_client_cert, "
                        "tls_client_key")
    if dashboard:
        p.add_argument("--dashboard", action="store_true", help="local cluster dashboard on")
    if progress:
        p.add_argument("--no-progress", action="store_true")


def cluster_kwargs(args: argparse.Namespace) -> dict:
    """The cluster options as keyword arguments of
    :func:`workflows.campaigns.cluster.dask_client`."""
    out = {"workers": getattr(args, "workers", 2), "scheduler": args.scheduler,
           "security": args.security, "scheduler_file": args.scheduler_file}
    if hasattr(args, "dashboard"):
        out["dashboard"] = args.dashboard
    return out


def vehicle_and_params(args: argparse.Namespace):
    """The vehicle (``--vehicle``, ``--model``) and the parameters (``--set``)."""
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.ascent.variants import with_values
    from fem.flight.definition.vehicle import load_vehicle

    named = [item for item in args.set or [] if "/" not in item.partition("=")[0]]
    paths = parse_set([item for item in args.set or [] if item not in named],
                      None, positive=False)
    vehicle = with_values(load_vehicle(args.vehicle), paths).with_model(args.model)
    return vehicle, Parameters(**parse_set(named, PARAMETER_NAMES))


def parse_profile(text: str | None):
    """``--pc-profile "M:ratio,M:ratio,..."``: chamber pressure ratio against Mach."""
    from fem.flight.ascent.trajectory import constant_pressure, tabulated_profile

    if text is None:
        return constant_pressure
    try:
        pairs = [tuple(float(v) for v in item.split(":")) for item in text.split(",")]
        mach, ratio = zip(*pairs, strict=True)
    except ValueError:
        raise InputError("--pc-profile: expected MACH:RATIO pairs separated by commas, "
                         f"e.g. 0:1,1:1.5, got {text!r}") from None
    return tabulated_profile(list(mach), list(ratio))


def pairs(values) -> list[list[float]]:
    """Complex numbers as ``[re, im]`` pairs."""
    return [[float(v.real), float(v.imag)] for v in values]
