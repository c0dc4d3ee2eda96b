"""The model's form: which of the paper's debatable choices an analysis makes.

Three choices decide whether and where the vehicle's elastic modes go unstable
(spec section 4, "Model form"); each is a switch, and named presets combine them:

* ``thrust_split``: where the thrust enters as a follower force.
  ``paper``: all of ``f_t`` at the tail (``K_nc1``), while the axial force ``P(x)``
  (eq 43) drops by ``p_c A_c`` at the motor front ``l_1``; the two are not in
  equilibrium for a rigid rotation (the free vehicle's rigid pitch pair sits near
  ``+-4.6i`` rad/s at lift-off). ``consistent``: ``f_t - p_c A_c`` at the tail plus a
  follower ``p_c A_c`` at ``l_1`` (the forward-closure pressure, which turns with the
  motor), exactly what ``P(x)`` implies.
* ``velocity_terms``: the velocity-induced curvature terms of the paper's kinetic
  energy ``T = 1/2 ∫ rhoA (w_t + c w_x)^2 + rhoI (w_xt + c w_xx)^2 dx``.
  ``paper``: as written (``c`` positive in ``+x``); ``reversed``: the four terms odd
  in ``c`` (``C_1, C_2, K_a1, K_a2``) with the opposite sign (``c`` positive in ``-x``,
  nose first, as the vehicle flies); ``off``: none of the six (``K_I, K_A, K_a1, K_a2,
  C_1, C_2``).
* ``mass_rate_damping``: ``C_rho = rhoA_dot N^T N + rhoI_dot N'^T N'`` ``on`` or ``off``
  (with ``rhoA_dot < 0`` it is a negative damping).

Presets: ``paper`` (the default; the spec as written), ``consistent-loads``
(``paper`` with the consistent thrust split) and ``body-frame`` (consistent loads,
no velocity-induced terms, no ``C_rho``: the classical flexible-vehicle model in a
body-fixed frame, where the structure's material is at rest).
"""

from collections.abc import Iterable
from typing import Literal

from pydantic import model_validator

from fem.terms import ALL_TERMS
from lvstab.errors import InputError
from lvstab.schema import Strict, validate

VELOCITY_TERMS = ("K_I", "K_A", "K_a1", "K_a2", "C_1", "C_2")
ODD_IN_SPEED = ("C_1", "C_2", "K_a1", "K_a2")  # linear in c or cdot
SWITCHES = {
    "thrust_split": ("paper", "consistent"),
    "velocity_terms": ("paper", "reversed", "off"),
    "mass_rate_damping": ("on", "off"),
}
PRESETS: dict[str, dict[str, str]] = {
    "paper": {"thrust_split": "paper", "velocity_terms": "paper", "mass_rate_damping": "on"},
    "consistent-loads": {"thrust_split": "consistent", "velocity_terms": "paper",
                         "mass_rate_damping": "on"},
    "body-frame": {"thrust_split": "consistent", "velocity_terms": "off",
                   "mass_rate_damping": "off"},
}
PRESET_NAMES = tuple(PRESETS)


class ModelForm(Strict):
    """A preset and, optionally, switches that override it.

    In a vehicle or campaign file either a preset name (``model: body-frame``) or a
    mapping (``model: {preset: paper, velocity_terms: reversed}``).
    """

    preset: Literal["paper", "consistent-loads", "body-frame"] = "paper"
    thrust_split: Literal["paper", "consistent"] | None = None
    velocity_terms: Literal["paper", "reversed", "off"] | None = None
    mass_rate_damping: Literal["on", "off"] | None = None

    @model_validator(mode="before")
    @classmethod
    def _from_name(cls, data: object) -> object:
        return {"preset": data} if isinstance(data, str) else data

    def switch(self, name: str) -> str:
        """The effective value of switch ``name``: the override, else the preset's."""
        value = getattr(self, name)
        return value if value is not None else PRESETS[self.preset][name]

    @property
    def switches(self) -> dict[str, str]:
        return {name: self.switch(name) for name in SWITCHES}

    @property
    def name(self) -> str:
        """The preset's name, or the preset with the switches that differ from it."""
        changed = [f"{k}={v}" for k, v in self.switches.items() if v != PRESETS[self.preset][k]]
        return self.preset + (f" ({', '.join(changed)})" if changed else "")

    @property
    def consistent_thrust(self) -> bool:
        return self.switch("thrust_split") == "consistent"

    def terms(self, base: Iterable[str] = ALL_TERMS) -> tuple[str, ...]:
        """The terms of ``base`` that this form switches on, in ``base``'s order."""
        off = set()
        if self.switch("velocity_terms") == "off":
            off |= set(VELOCITY_TERMS)
        if self.switch("mass_rate_damping") == "off":
            off.add("C_rho")
        return tuple(name for name in base if name not in off)

    @property
    def negated(self) -> frozenset[str]:
        """Terms that enter with the opposite sign."""
        return frozenset(ODD_IN_SPEED if self.switch("velocity_terms") == "reversed" else ())

    def as_dict(self) -> dict:
        return {"preset": self.preset, "name": self.name, **self.switches}


def model_form(value: "ModelForm | str | dict | None") -> ModelForm:
    """A :class:`ModelForm` from a preset name, a mapping, or ``None`` (``paper``);
    an unknown name is an :class:`InputError` listing the allowed ones.
    """
    if isinstance(value, ModelForm):
        return value
    if value is None:
        return ModelForm()
    if isinstance(value, str) and value not in PRESETS:
        raise InputError(f"model: expected a preset among {', '.join(PRESET_NAMES)}, "
                         f"got {value!r}")
    return validate(ModelForm, value, prefix="model: ")
