"""Mutation check: plausible bugs put into the code one at a time, each against the
tests that cover it; every one must make a test fail.

    python scripts/mutate.py [--json] [--only NAME ...] [--list]

Each mutation replaces one exact snippet (or a few, for a bug made in the code and in
its test oracle alike) and runs its tests. The tree is restored after every run,
whatever happens: the original files are copied to ``.mutate-backup/`` first and
copied back in a ``finally`` (and on SIGTERM, and at the next start if a run was
killed). A snippet that no longer occurs exactly once is an error: keep the list
current as the code moves.

JSON (``--json``, the last line): ``mutations``, ``killed``, ``survived`` (names),
``seconds``.
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BACKUP = ROOT / ".mutate-backup"


@dataclass(frozen=True)
class Mutation:
    name: str
    edits: tuple[tuple[str, str, str], ...]  # (file, old, new)
    tests: tuple[str, ...]  # pytest arguments


def m(name: str, file: str, old: str, new: str, *tests: str) -> Mutation:
    return Mutation(name, ((file, old, new),), tests)


MUTATIONS = [
    # -- FE core ------------------------------------------------------------------------
    Mutation("K_I sign flipped in the code and the loop oracle alike", (
        ("fem/terms.py", 'Term("K_I", "K", -1,', 'Term("K_I", "K", +1,'),
        ("tests/oracle.py", 'k -= sign("K_I") * dx', 'k += sign("K_I") * dx')),
        ("tests/fem/test_terms_table.py",)),
    m("C_1 not skew", "fem/terms.py",
      "Integral(0, 1, lambda f: f.rhoA * f.c, skew=True)",
      "Integral(0, 1, lambda f: f.rhoA * f.c, skew=False)", "tests/fem/test_assembly.py"),
    m("tail follower at (w_x, w) instead of (w, w_x)", "fem/assembly.py",
      'followers = [(-1, 2, 3, loads.thrust, "K_nc1")',
      'followers = [(-1, 3, 2, loads.thrust, "K_nc1")', "tests/fem/test_assembly.py"),
    m("too few Gauss points", "fem/quadrature.py", "    return p + 2\n", "    return p\n",
      "tests/fem/test_assembly.py"),
    m("interior mode without its zero slope at xi = 1", "fem/elements.py",
      "bubble = xi**2 * (1 - xi) ** 2", "bubble = xi**2 * (1 - xi)",
      "tests/fem/test_validation.py"),
    m("one rigid-body mode for a free-free beam", "fem/mesh.py",
      "return max(0, 2 - constraints)", "return max(0, 1 - constraints)",
      "tests/fem/test_stability.py", "tests/fem/test_eigen.py"),
    m("state matrix with +M^-1 K", "fem/eigen.py",
      "cholesky(m.M)).neg_()", "cholesky(m.M))", "tests/fem/test_eigen.py"),
    m("near-axis correction picks the far eigenvalues", "fem/eigen.py",
      "pick = (values.real > -band * values.abs()) & (values.imag >= 0)",
      "pick = (values.real < -band * values.abs()) & (values.imag >= 0)",
      "tests/fem/test_reduced_flight.py"),
    m("unstable only above 1e-3 omega_1", "fem/stability.py",
      "SIGMA_TOL = 1e-6  # relative to omega_1", "SIGMA_TOL = 1e-3  # relative to omega_1",
      "tests/fem/test_stability.py"),
    m("tracking without the predictor", "fem/tracking.py",
      "values + slope * (params - last)[:, None]", "values + 0 * slope",
      "tests/fem/test_tracking.py", "-k", "crossing"),
    m("case files: the load multiplier leaves the followers", "fem/case.py",
      "thrust=t(load_factor * ld.follower.tail)", "thrust=t(ld.follower.tail)",
      "tests/fem/test_validation.py"),
    # -- the onset search ---------------------------------------------------------------
    m("an instability at the sweep start dropped", "fem/flight/march.py",
      "mode[i], float(omega1[i]), at_start=g == 0)", "mode[i], float(omega1[i]), at_start=False)",
      "tests/fem/test_march.py", "-k", "start"),
    m("the march stops at the first instability with branches asked for",
      "fem/flight/march.py", "                or len(self.branch_brackets[row]) < self.branches)",
      "                or False)", "tests/fem/test_branch_onsets.py"),
    m("a branch's onset at its bracket's right end (no secant step)", "fem/flight/branch_onsets.py",
      "branch_mach[row, k - 1], branch_censored[row, k - 1] = locate(b).value, False",
      "branch_mach[row, k - 1], branch_censored[row, k - 1] = b.right, False",
      "tests/fem/test_branch_onsets.py"),
    m("a solve failing past the onset fails the sample", "fem/flight/march.py",
      "                if self._onsets_found(row):\n                    self.branches_lost[row]",
      "                if False:\n                    self.branches_lost[row]",
      "tests/fem/test_branch_onsets.py", "-k", "failing_past"),
    m("a branch lost to a failed solve reported censored (safe)", "fem/flight/branch_onsets.py",
      "    branch_mach[lost], branch_censored[lost] = np.nan, False",
      "    branch_mach[lost], branch_censored[lost] = branch_mach[lost], True",
      "tests/fem/test_branch_onsets.py", "-k", "failing_past"),
    m("a coalescence flutter assigned to the upper mode", "fem/flight/branch_onsets.py",
      "k = int(mode[near].min())", "k = int(mode[near].max())",
      "tests/fem/test_branch_onsets.py"),
    m("a branch's limit state from the lowest onset", "workflows/studies/limit_states.py",
      "            return _margin(r, m_req, k), _slopes(r, space.names, k)",
      "            return _margin(r, m_req), _slopes(r, space.names, k)",
      "tests/workflows/test_rare_events.py", "-k", "branch"),
    m("the old 0.05 Mach grid", "fem/flight/onset.py",
      "W_MIN = 0.01  # Mach", "W_MIN = 0.05  # Mach", "tests/fem/test_march.py", "-k",
      "narrower"),
    m("bisection tolerance x50", "fem/flight/onset.py", "tol: float = 1e-3,", "tol: float = 5e-2,",
      "tests/fem/test_bisection.py", "-k", "located"),
    # -- the vehicle in flight ----------------------------------------------------------
    m("damping frequency not scaled with sqrt(stiffness_scale): full model",
      "fem/flight/coefficients.py", "return omega1 * np.sqrt(scale)",
      "return omega1 * scale**0", "tests/fem/test_reduced_flight.py"),
    m("damping frequency not scaled with sqrt(stiffness_scale): kernel",
      "fem/flight/coefficients.py", "return 2 * zeta * np.sqrt(scale) / omega1",
      "return 2 * zeta / omega1 + 0 * scale",
      "tests/fem/test_onset.py", "-k", "perturbed_parameters"),
    m("the stiffness field linearised", "fem/flight/coefficients.py",
      "return EI0 * np.exp(np.where(np.isfinite(log_stiffness), log_stiffness, 0.0))",
      "return EI0 * (1 + np.where(np.isfinite(log_stiffness), log_stiffness, 0.0))",
      "tests/fem/test_coefficients.py"),
    m("the stiffness scale left out of EI", "fem/flight/coefficients.py",
      '"EI": (Pair("EI0", "s"),),', '"EI": (Pair("EI0", "one"),),',
      "tests/fem/test_coefficients.py"),
    m("normal_force_scale ignored", "fem/flight/coefficients.py",
      '"normal_force_slope": (Pair("dCN", "nfs"),),',
      '"normal_force_slope": (Pair("dCN", "one"),),',
      "tests/fem/test_onset.py", "-k", "perturbed_parameters"),
    m("burned propellant left in the mass matrix", "fem/flight/coefficients.py",
      '"rhoA": (Pair("rhoA0", "one"), Pair("u", "minus_b")),',
      '"rhoA": (Pair("rhoA0", "one"), Pair("u", "one")),', "tests/fem/test_onset.py", "-k",
      "perturbed_parameters"),
    m("skin friction left out of the acceleration", "fem/flight/trajectory.py",
      "sensed = (perf.thrust - f_s - p_x * v.mesh.length) / mass",
      "sensed = (perf.thrust - f_s) / mass", "tests/fem/test_vehicle.py"),
    m("exit velocity without the square root (the paper's misprint)", "fem/flight/propulsion.py",
      "V_e = np.sqrt(2 * g / (g - 1) * R * T * (1 - ratio ** ((g - 1) / g)))",
      "V_e = (2 * g / (g - 1) * R * T * (1 - ratio ** ((g - 1) / g)))",
      "tests/fem/test_physics.py"),
    m("cone drag constant off by ten", "fem/flight/aerodynamics.py",
      "return (0.083 + 0.096 / m**2)", "return (0.83 + 0.096 / m**2)",
      "tests/fem/test_physics.py"),
    m("density and pressure swapped in the atmosphere table", "fem/flight/atmosphere.py",
      "values = np.stack([a.density, a.pressure, a.speed_of_sound, a.dynamic_viscosity])",
      "values = np.stack([a.pressure, a.density, a.speed_of_sound, a.dynamic_viscosity])",
      "tests/fem/test_physics.py"),
    m("body frame keeps C_rho", "fem/flight/model_form.py",
      '''"body-frame": {"thrust_split": "consistent", "velocity_terms": "off",
                   "mass_rate_damping": "off"},''',
      '''"body-frame": {"thrust_split": "consistent", "velocity_terms": "off",
                   "mass_rate_damping": "on"},''', "tests/fem/test_model_form.py"),
    m("consistent split as the paper's", "fem/flight/coefficients.py",
      "        return state.thrust - closure, closure",
      "        return state.thrust, np.zeros_like(closure)", "tests/fem/test_model_form.py"),
    m("the burned propellant's mass left ahead in the axial force", "fem/flight/coefficients.py",
      'Pair("mu", "minus_a_b")', 'Pair("mu", "a")',
      "tests/fem/test_coefficients.py", "-k", "eq_43"),
    # -- flight control ---------------------------------------------------------------
    m("the rate gyro reads the slope, not the rotation", "fem/flight/control.py",
      "vectors = torch.stack([b, h, -e_ss, -e_sr, phi, trans], dim=1)",
      "vectors = torch.stack([b, h, -e_ss, e_sr, phi, trans], dim=1)",
      "tests/fem/test_control.py", "-k", "rigid_body_limit"),
    m("the nozzle's inertia without its arm squared", "fem/flight/control.py",
      "h = m_e * l_e * e_wg + (m_e * l_e * l_e + I_e) * e_sg",
      "h = m_e * l_e * e_wg + (m_e * l_e + I_e) * e_sg",
      "tests/fem/test_control.py", "-k", "tail_wags"),
    m("the schedule without the translation's coupling", "fem/flight/control.py",
      "R = (c * e - a * Q) / (g * a + beta * c)", "R = (-a * Q) / (g * a)",
      "tests/fem/test_control.py", "-k", "rigid_body_limit"),
    m("the Pade delay's lag with the wrong sign", "fem/flight/control.py",
      "out.append((one, np.where(has, -c1, 2e3)", "out.append((one, np.where(has, c1, 2e3)",
      "tests/fem/test_control.py", "-k", "confirmed"),
    m("the disk margin of S alone", "fem/flight/margins.py",
      "np.where(np.isfinite(L), np.abs((1 - L) / (1 + L)), 1.0)",
      "np.where(np.isfinite(L), np.abs(2 / (1 + L)), 1.0)",
      "tests/fem/test_control.py", "-k", "python_control"),
    m("the upper gain margin from the farthest crossover", "fem/flight/margins.py",
      "20 * np.log10(above.min()) if above.size else np.nan",
      "20 * np.log10(above.max()) if above.size else np.nan",
      "tests/fem/test_control.py", "-k", "nearest"),
    # -- data-book vehicles, the locus, the first-order blocks --------------------------
    m("a first-order section's output without its feedthrough correction",
      "fem/flight/control.py", "C2 = (b0 - b1 * a0)[:, None, None]",
      "C2 = b0[:, None, None]", "tests/fem/test_databook.py", "-k", "switched_off"),
    m("the first-order actuator's pole at minus its gain doubled", "fem/flight/control.py",
      "A[:, nf : nf + 1, :] = torch.cat([w * C_f, -w], dim=2)",
      "A[:, nf : nf + 1, :] = torch.cat([w * C_f, -2 * w], dim=2)",
      "tests/fem/test_databook.py", "-k", "hand_polynomial"),
    m("the integral term's zero at -K_I/2", "fem/flight/control.py",
      "out.append((one, np.where(has, law.integral, 1e3), np.where(has, 0.0, 1e3)))",
      "out.append((one, np.where(has, law.integral / 2, 1e3), np.where(has, 0.0, 1e3)))",
      "tests/fem/test_databook.py", "-k", "hand_polynomial or python_control"),
    m("the rate gyro's input gain omega_g for omega_g^2", "fem/flight/control.py",
      "B_g[:, 1, 1] = w * w", "B_g[:, 1, 1] = w",
      "tests/fem/test_databook.py", "-k", "hand_polynomial"),
    m("the margins' rate weight without the gyro's damping", "fem/flight/control.py",
      "Ky[..., 1] = Ky[..., 1] * w * w / (s * s + 2 * z * w * s + w * w)",
      "Ky[..., 1] = Ky[..., 1] * w * w / (s * s + w * w)",
      "tests/fem/test_databook.py", "-k", "python_control"),
    m("an undamped mode's frequency left on its pole", "fem/flight/margins.py",
      "    if on_pole.any():  # 0/0 there", "    if False:  # 0/0 there",
      "tests/fem/test_databook.py", "-k", "undamped"),
    m("the slosh coupling mu_p without the hinge arm", "fem/flight/databook/plant.py",
      'mu_p = m_p * hinge * a / n["inertia"][:, None]  # batch x p',
      'mu_p = m_p * a / n["inertia"][:, None]  # batch x p',
      "tests/fem/test_databook_slosh.py", "-k", "eqs_80"),
    m("the pendulum's gimbal force with the thrust's sign flipped", "fem/flight/databook/plant.py",
      "G[:, e:, 0] = -(-n[\"thrust\"][:, None] / n[\"mass\"][:, None]",
      "G[:, e:, 0] = -(n[\"thrust\"][:, None] / n[\"mass\"][:, None]",
      "tests/fem/test_databook_slosh.py", "-k", "eq_79s"),
    m("a pole named by its smallest share", "fem/flight/margins.py",
      "kinds = np.asarray(groups, dtype=object)[totals.argmax(axis=-1)]",
      "kinds = np.asarray(groups, dtype=object)[totals.argmin(axis=-1)]",
      "tests/fem/test_databook_slosh.py", "-k", "python_control"),
    m("a Jordan block at the origin left as it is", "fem/flight/margins.py",
      "    if bool(bad.any()):", "    if False:",
      "tests/fem/test_databook_slosh.py", "-k", "eqs_80"),
    m("a rotation slope taken as w_x", "fem/flight/databook/spec.py",
      'return -1.0 if self.slope == "rotation" else 1.0', "return 1.0",
      "tests/fem/test_cr826.py", "-k", "gain_factors"),
    m("slopes converted per ft as if per m", "fem/flight/databook/units.py",
      '"slope": (("rad/ft", "1/ft"), 1 / 0.3048)', '"slope": (("rad/ft", "1/ft"), 0.3048)',
      "tests/fem/test_databook.py", "-k", "units"),
    m("a mode's gimbal force without the square root of its mass", "fem/flight/databook/plant.py",
      'G[:, RIGID:e, 0] = n["thrust"][:, None] * n["gimbal"] / root',
      'G[:, RIGID:e, 0] = n["thrust"][:, None] * n["gimbal"] / root**2',
      "tests/fem/test_databook.py", "-k", "hand_polynomial"),
    m("the zero-frequency crossover's factor |L(0)| for 1 / |L(0)|", "fem/flight/margins.py",
      "return np.where(ok, 1.0 / np.abs(L0), np.nan)", "return np.where(ok, np.abs(L0), np.nan)",
      "tests/fem/test_databook.py", "-k", "zero_frequency"),
    m("the locus's crossing without the secant step to Re = 0", "fem/flight/locus.py",
      "    return g if abs(g - mid) <= 1e-3 * hi else mid", "    return mid",
      "tests/workflows/test_databook_cli.py", "-k", "agrees_with_its_margins"),
    m("the gust response's residues without the pole", "fem/flight/responses.py",
      "terms = np.exp(np.outer(t, poles)) / (poles * slope)",
      "terms = np.exp(np.outer(t, poles)) / slope",
      "tests/fem/test_cr826.py", "-k", "gust"),
    m("the data book's mu_c from +phi b", "fem/flight/databook/export.py",
      '"mu_c": float(-(phi @ b) / J)', '"mu_c": float((phi @ b) / J)',
      "tests/fem/test_databook_export.py", "-k", "reduced_routes"),
    m("the exported mode's generalised mass for a unit shape", "fem/flight/databook/export.py",
      '"generalised_mass": scale**2,', '"generalised_mass": 1.0,',
      "tests/fem/test_databook_export.py", "-k", "reduced_routes"),
    # -- uncertainty quantification -----------------------------------------------------
    m("p_failure divided by all samples, failed solves included", "uq/estimators.py",
      'n=n, n_below=k, m_req=m_req, p_failure=k / n if n else float("nan"),',
      'n=n, n_below=k, m_req=m_req, p_failure=k / onset.size if n else float("nan"),',
      "tests/uq/test_estimators.py"),
    m("quantile q read as 1 - q", "uq/estimators.py",
      '"value": float(np.quantile(x, q)) if n else float("nan"),',
      '"value": float(np.quantile(x, 1 - q)) if n else float("nan"),',
      "tests/uq/test_estimators.py"),
    m("Clopper-Pearson lower limit at alpha instead of alpha / 2", "uq/estimators.py",
      "stats.beta.ppf(alpha / 2, k, n - k + 1)", "stats.beta.ppf(alpha, k, n - k + 1)",
      "tests/uq/test_estimators.py"),
    m("lognormal with the coefficient of variation unsquared", "uq/distributions.py",
      "sigma2 = np.log1p((self.std / self.mean) ** 2)", "sigma2 = np.log1p(self.std / self.mean)",
      "tests/uq/test_sampling.py"),
    m("Latin hypercube silently plain Monte Carlo", "uq/sampling.py",
      "return qmc.LatinHypercube(d, seed=rng).random(n)", "return rng.random((n, d))",
      "tests/uq/test_sampling.py"),
    # -- campaigns ----------------------------------------------------------------------
    m("n_chunks rounded down", "workflows/campaigns/directory.py",
      '"n_chunks": -(-n // config.solver.chunk)', '"n_chunks": max(1, n // config.solver.chunk)',
      "tests/workflows/test_lifecycle.py", "-k", "awkward"),
    m("the samples-hash check removed", "workflows/campaigns/directory.py",
      'if not samples_path.is_file() or file_digest(samples_path) != manifest["samples_hash"]:',
      "if not samples_path.is_file():", "tests/workflows/test_lifecycle.py", "-k", "integrity"),
    m("the config hash ignores the vehicle", "workflows/campaigns/config.py",
      'text = json.dumps({"config": self.normalised(), "vehicle": vehicle}, sort_keys=True)',
      'text = json.dumps({"config": self.normalised()}, sort_keys=True)',
      "tests/workflows/test_lifecycle.py", "-k", "integrity"),
    m("parts read without verifying their recorded hashes", "workflows/campaigns/directory.py",
      "        problems = self.damaged()\n", "        problems = {}\n",
      "tests/workflows/test_integrity.py", "-k", "damaged_part"),
    # -- surrogate and report -----------------------------------------------------------
    m("calibration quantile 0.95 -> 0.995", "surrogates/training.py",
      "model.calibration = float(np.quantile(ratio, 0.95) / Z95)",
      "model.calibration = float(np.quantile(ratio, 0.995) / Z95)",
      "tests/surrogates/test_model.py", "-k", "calibrated"),
    m("the predicted interval x 10", "surrogates/model.py",
      "return Prediction(mean.astype(float), (self.calibration * spread).astype(float),",
      "return Prediction(mean.astype(float), (10 * self.calibration * spread).astype(float),",
      "tests/surrogates/test_model.py", "-k", "calibrated"),
    m("every failure probability on the report page x 100", "workflows/reports/page.py",
      "f\"{escape(fmt(key, value))}</span>\")",
      "f\"{escape(fmt(key, value * 100 if 'p_failure' in key else value))}</span>\")",
      "tests/workflows/test_campaign_report.py", "-k", "summary_number"),
    # -- rare events, storage, hardening (issues 11, 14, 16) ------------------------------
    m("the onset gradient's sign flipped", "fem/flight/gradient.py",
      "out[rows] = (-d_theta / d_mach).T", "out[rows] = (d_theta / d_mach).T",
      "tests/fem/test_gradient.py"),
    m("the Nataf Jacobian inverted", "uq/space.py",
      "scale = stats.norm.pdf(y) / density", "scale = density / stats.norm.pdf(y)",
      "tests/uq/test_form.py", "-k", "lognormal"),
    m("importance weights of the wrong sign", "uq/simulation.py",
      "return u, np.exp(-u @ center + center.dot(center) / 2)",
      "return u, np.exp(u @ center - center.dot(center) / 2)",
      "tests/uq/test_rare_events.py", "-k", "linear"),
    m("Breitung's correction inverted", "uq/form.py",
      "breitung = pf_form * np.prod(1 + beta * kappa) ** -0.5",
      "breitung = pf_form * np.prod(1 + beta * kappa) ** 0.5",
      "tests/uq/test_form.py", "-k", "parabolic"),
    m("failed solves counted as safe", "workflows/studies/limit_states.py",
      'return np.where(r["status"].eq("ok"), onset - m_req, -np.inf)',
      'return np.where(r["status"].eq("ok"), onset - m_req, np.inf)',
      "tests/workflows/test_limit_states.py", "-k", "failed"),
    m("the one-writer lock never taken", "lvstab/storage.py",
      "        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)\n", "        pass\n",
      "tests/workflows/test_integrity.py", "-k", "one_writer"),
    m("YAML aliases let through", "lvstab/schema.py",
      "if self.check_event(yaml.AliasEvent):", "if False:",
      "tests/test_schema.py", "-k", "alias"),
    m("the report unescaped", "workflows/reports/page.py",
      "autoescape=True, undefined", "autoescape=False, undefined",
      "tests/workflows/test_campaign_report.py", "-k", "hostile"),
    # -- vehicle inputs, stiffness field, flight conditions (issue 13) -------------------
    m("a scaled path takes the draw as the value", "fem/flight/variants.py",
      "new = float(value) * nominal if scale else float(value)",
      "new = float(value)", "tests/fem/test_variants.py"),
    m("per-sample parts summed with the first sample's set", "fem/flight/reduced.py",
      "out[mine] = _weighted_sum(w[mine, index], parts[one, index])",
      "out[mine] = _weighted_sum(w[mine, index], parts[0, index])",
      "tests/fem/test_variants.py"),
    m("per-sample bases of the nominal stiffness", "fem/flight/reduced.py",
      'props = Properties(t(f["EI0"]), t(f["rhoA0"]), t(f["rhoI0"]))',
      'props = Properties(t(np.asarray(f["EI0"])[..., :1, :]), t(f["rhoA0"]), t(f["rhoI0"]))',
      "tests/fem/test_variants.py"),
    m("a field direction moved by the step twice", "fem/flight/gradient.py",
      "shift = (sign * h)[:, None] * variants.directions[name][None]",
      "shift = 2 * (sign * h)[:, None] * variants.directions[name][None]",
      "tests/fem/test_variants.py"),
    m("KL modes without the quadrature weights", "uq/fields.py",
      "modes = vectors[:, order] / root[:, None]", "modes = vectors[:, order]",
      "tests/uq/test_fields.py"),
    m("KL truncation one term short", "uq/fields.py",
      "m = int(np.searchsorted(share, variance_share * (1 - 1e-12))) + 1",
      "m = int(np.searchsorted(share, variance_share * (1 - 1e-12)))",
      "tests/uq/test_fields.py"),
    m("cross-flow term of the radius, not the diameter", "fem/flight/aerodynamics.py",
      "return 2.0 * eta * crossflow_drag * np.abs(alpha0) * 2.0 * r(x)",
      "return 2.0 * eta * crossflow_drag * np.abs(alpha0) * r(x)",
      "tests/fem/test_flight_conditions.py"),
    m("the velocity terms with the whole speed at a trim angle", "fem/flight/coefficients.py",
      '"c2": c * c, "cx2": cx * cx, "c": cx,', '"c2": c * c, "cx2": cx * cx, "c": c,',
      "tests/fem/test_flight_conditions.py"),
    m("gravity turn without its turn rate", "fem/flight/trajectory.py",
      "turn = G0 * np.sin(gamma) / (c * cdot) if turning else np.zeros(n)",
      "turn = np.zeros(n)", "tests/fem/test_flight_conditions.py"),
    m("campaign field columns from the wrong coefficients", "workflows/campaigns/evaluate.py",
      "        log = kl.field(xi)\n", "        log = kl.field(xi[::-1])\n",
      "tests/workflows/test_vehicle_inputs.py::test_a_campaign_over_a_segment_payload_and_field_runs"),
    # -- issues 21, 22, 27: portable burnout, symmetric trim, element integrals, training
    # either guard alone covers the knife edge the test draws (the terminal event's
    # shortfall is well inside the tolerance): the bug is losing both, as before
    Mutation("burnout decided by the last bits of the terminal event", (
        ("fem/flight/trajectory.py", "        if self._terminated:\n"
         "            reached[:, -1] = True\n", ""),
        ("fem/flight/trajectory.py",
         "reached = burned >= propellant[:, None] * (1 - BURNOUT_TOLERANCE)",
         "reached = burned >= propellant[:, None]")), ("tests/fem/test_trajectory.py",)),
    m("the trim angle's sign kept in the cross flow", "fem/flight/aerodynamics.py",
      "crossflow_drag * np.abs(alpha0) * 2.0", "crossflow_drag * alpha0 * 2.0",
      "tests/fem/test_flight_conditions.py", "-k", "even"),
    m("a central difference across the trim angle's kink", "fem/flight/gradient.py",
      "d_theta[j, np.abs(_path_value(here.variants, name, n)) <= steps[j]] = np.nan", "pass",
      "tests/fem/test_flight_conditions.py", "-k", "undefined"),
    m("the exponential kernel's diagonal by Gauss points", "uq/fields.py",
      "        np.fill_diagonal(B, 2 * length * h - 2 * length**2 * -np.expm1(-h / length))\n",
      "", "tests/uq/test_fields.py"),
    m("renormalised by the variance, not its square root", "uq/fields.py",
      "return self.modes / np.sqrt(self.retained_pointwise)[:, None]",
      "return self.modes / self.retained_pointwise[:, None]", "tests/uq/test_fields.py"),
    m("a stored field read with the new quadrature", "workflows/campaigns/config.py",
      'FIELD_KEYS_BEFORE = {"renormalise": False, "quadrature": "centres"}',
      'FIELD_KEYS_BEFORE = {"renormalise": False, "quadrature": "elements"}',
      "tests/workflows/test_vehicle_inputs.py", "-k", "round_trip"),
    m("a member kept at another member's best state", "surrogates/training.py",
      "state[k] = torch.where(pick, v.detach(), state[k])",
      "state[k] = torch.where(pick.any(), v.detach(), state[k])",
      "tests/surrogates/test_model.py", "-k", "own_best"),
    m("the widest width kept whatever its loss", "surrogates/training.py",
      "chosen = min(widths, key=losses.get)", "chosen = max(widths)",
      "tests/surrogates/test_model.py", "-k", "width"),
    # -- issue 29: the second round, one or more per area the suite let through --------
    m("subset simulation: the threshold one order statistic high", "uq/simulation.py",
      "threshold = float(values[order[n_chains - 1]])",
      "threshold = float(values[order[n_chains]])",
      "tests/uq/test_simulation.py", "-k", "level_threshold"),
    m("subset simulation: the CoV without the chains' correlation", "uq/simulation.py",
      "level_cov2 = (1 - p_level) / (values.size * p_level) * (1 + gamma)",
      "level_cov2 = (1 - p_level) / (values.size * p_level)",
      "tests/uq/test_simulation.py", "-k", "repeated_runs"),
    m("FORM's beta as the design point's distance (unsigned)", "uq/form.py",
      "beta = float(alpha.dot(u))", "beta = float(np.linalg.norm(u))",
      "tests/uq/test_form.py", "-k", "origin_fails"),
    m("squared-exponential kernel without its factor 1/2", "uq/fields.py",
      "return np.exp(-0.5 * d * d)", "return np.exp(-d * d)",
      "tests/uq/test_fields.py", "-k", "squared"),
    m("the Nataf Jacobian with L transposed", "uq/space.py",
      "return scale[:, :, None] * chol[None]", "return scale[:, :, None] * chol.T[None]",
      "tests/uq/test_space.py", "-k", "jacobian"),
    m("the at-start share over every run, failed solves too", "uq/estimators.py",
      'shares["at_start"] = float(np.mean(at_start[ok]))',
      'shares["at_start"] = float(np.mean(at_start))',
      "tests/uq/test_estimators.py", "-k", "shares"),
    m("the instability shares over every run, failed solves too", "uq/estimators.py",
      "shares = {name: float(np.mean(t == name)) if n",
      "shares = {name: float(np.mean(kind == name)) if n",
      "tests/uq/test_estimators.py", "-k", "shares"),
    m("the onset gradient's Mach derivative one-sided", "fem/flight/gradient.py",
      "    low = mach - MACH_STEP\n", "    low = mach + 0.0\n",
      "tests/fem/test_gradient.py", "-k", "central"),
    Mutation("the onset gradient's parameter derivative one-sided", (
        ("fem/flight/gradient.py",
         "        for sign in (1.0, -1.0):\n            for other in NAMES:",
         "        for sign in (1.0, 0.0):\n            for other in NAMES:"),
        ("fem/flight/gradient.py", "/ (2 * np.stack(steps))", "/ np.stack(steps)")),
        ("tests/fem/test_gradient.py", "-k", "central")),
    m("the onset gradient's step blind to the value's scale", "fem/flight/gradient.py",
      "h = REL_STEP * values[name] if name in NAMES",
      "h = REL_STEP + 0 * values[name] if name in NAMES",
      "tests/fem/test_gradient.py", "-k", "central"),
    m("a sample's field valid when any of its values is finite", "fem/flight/variants.py",
      "bad = ~np.all(np.isfinite(log), axis=1)", "bad = ~np.any(np.isfinite(log), axis=1)",
      "tests/fem/test_variants.py", "-k", "non_finite"),
    m("the pitch-over angle taken in radians", "fem/flight/trajectory.py",
      "y0[3 * n :] = np.radians(flight.pitch_over_deg)", "y0[3 * n :] = flight.pitch_over_deg",
      "tests/fem/test_flight_conditions.py", "-k", "pitch_over_angle"),
    m("a campaign run without the directory lock", "workflows/campaigns/lifecycle.py",
      '    with directory_lock(campaign.path, "campaign"):\n        return _execute(',
      "    if True:\n        return _execute(",
      "tests/workflows/test_integrity.py", "-k", "takes_the_lock"),
    m("status without the input files' digests", "workflows/campaigns/manifest.py",
      "if not (path / name).is_file() or file_digest(path / name) != files.get(name)]",
      "if not (path / name).is_file()]",
      "tests/workflows/test_integrity.py", "-k", "changed_input"),
    m("the censoring probability as the sigmoid of the mean logit", "surrogates/model.py",
      "p_censored[start:stop] = (0.5 + 0.5 * np.tanh(out[..., 1] / 2)).mean(0)",
      "p_censored[start:stop] = 0.5 + 0.5 * np.tanh(out[..., 1].mean(0) / 2)",
      "tests/surrogates/test_model.py", "-k", "members_mean"),
    m("the report's quadratic baseline showing the GP's RMSE",
      "workflows/reports/campaign_report.py",
      '"rmse_quadratic": metrics["rmse_quadratic"],', '"rmse_quadratic": metrics["rmse_gp"],',
      "tests/workflows/test_campaign_report.py", "-k", "baselines"),
    m("the page's baseline labels swapped", "workflows/reports/templates/report.html.j2",
      'surface RMSE {{ num("surrogate.rmse_quadratic") }}, Gaussian process RMSE '
      '{{ num("surrogate.rmse_gp") }}',
      'surface RMSE {{ num("surrogate.rmse_gp") }}, Gaussian process RMSE '
      '{{ num("surrogate.rmse_quadratic") }}',
      "tests/workflows/test_campaign_report.py", "-k", "baselines"),
    # -- modal test calibration ---------------------------------------------------------
    m("the article's modes counted from the rigid-body ones", "fem/flight/modal_survey.py",
      "wanted = slice(N_LOW, N_LOW + k)", "wanted = slice(N_LOW - 1, N_LOW - 1 + k)",
      "tests/fem/test_modal_survey.py", "-k", "assembled"),
    m("the article's mass with all its propellant whatever the load",
      "fem/flight/modal_survey.py", "burned = (1.0 - self.load) * v.propellant_mass",
      "burned = 0.0 * v.propellant_mass", "tests/fem/test_modal_survey.py", "-k", "right_way"),
    m("the strain-energy derivative without its multiplier", "fem/flight/modal_survey.py",
      ".sum(2).transpose(1, 2).numpy() * m[:, None, :]", ".sum(2).transpose(1, 2).numpy()",
      "tests/fem/test_modal_survey.py", "-k", "strain_energy"),
    m("the fleet's mass changes ignored by the article", "fem/flight/modal_survey.py",
      "if not general and not (fleet.varied & MASS_FIELDS):", "if not general:",
      "tests/fem/test_modal_survey.py", "-k", "changes_the_mass"),
    m("a scaled E/rho path read as absolute", "workflows/studies/likelihood.py",
      "ratio = xs[:, j] if scaled else xs[:, j] / nominal",
      "ratio = xs[:, j] / nominal", "tests/workflows/test_calibration.py", "-k", "library_ranks"),
    m("the lognormal error's log-std taken as std_hz itself", "workflows/studies/likelihood.py",
      "r = (np.log(f) - np.log(f_m)) / (std / f_m)", "r = (np.log(f) - np.log(f_m)) / std",
      "tests/workflows/test_calibration.py", "-k", "conjugate"),
    m("the shapes' residual without the fitted scale", "workflows/studies/likelihood.py",
      "r = (measured[None] - scale[:, None] * model)", "r = (measured[None] - model)",
      "tests/workflows/test_calibration.py", "-k", "pairing"),
    m("an ambiguous pairing by MAC not reported", "workflows/studies/likelihood.py",
      "            if m[k - 1] < MAC_FLOOR:", "            if m[k - 1] < 0.0:",
      "tests/workflows/test_calibration.py", "-k", "pairing"),
    m("the posterior's prior term dropped", "uq/bayes.py",
      "out = -0.5 * np.sum(z * z, axis=1)", "out = 0.0 * np.sum(z * z, axis=1)",
      "tests/uq/test_bayes.py", "-k", "conjugate"),
    m("Kish's effective sample size without its square", "uq/bayes.py",
      "return Reweighted(w, float(1.0 / np.sum(w * w)))",
      "return Reweighted(w, float(1.0 / np.sum(w)))", "tests/uq/test_bayes.py", "-k",
      "reweighting"),
    m("the copula's conditional mean left out", "uq/space.py",
      "yo = yk @ gain.T + rng.standard_normal", "yo = 0.0 * yk @ gain.T + rng.standard_normal",
      "tests/uq/test_bayes.py", "-k", "copula"),
    # -- several ways to fail -------------------------------------------------------------
    m("every failure sample counted as covered by a design point", "uq/automatic.py",
      "return failing[reach.max(axis=1) < COVERED_SHARE]",
      "return failing[reach.max(axis=1) < -np.inf]",
      "tests/uq/test_automatic.py", "-k", "nobody_covers"),
    m("the system's inclusion-exclusion without its alternating sign", "uq/design_points.py",
      "p += (-1) ** (size + 1) * _orthant(", "p += _orthant(",
      "tests/uq/test_design_points.py", "-k", "exact_for_linear"),
    m("FORM's trial steps with forward-difference gradients again", "uq/form.py",
      "            if g.has_gradient:  # the gradient comes with the value: one call",
      "            if True:  # the gradient comes with the value: one call",
      "tests/uq/test_form.py", "-k", "accepted_iterates"),
    m("SLSQP asked for a finer objective than forward differences resolve", "uq/form.py",
      'options={"ftol": (tol * 1e-1) ** 2', 'options={"ftol": (tol * 1e-2) ** 2',
      "tests/uq/test_form.py", "-k", "accepted_iterates"),
    m("SLSQP's difference gradients evaluated afresh at a point it keeps", "uq/form.py",
      "        if key not in gradients:", "        if True:",
      "tests/uq/test_form.py", "-k", "accepted_iterates"),
    m("point masses left out of the reduced route's lift-off parts", "fem/flight/reduced.py",
      "points=any(pair.field in POINT_FIELDS for pair in pairs)", "points=False",
      "tests/fem/test_vehicle_masses.py", "-k", "reduced_parts"),
    m("point masses in every reduced part (the burned part's too)", "fem/flight/reduced.py",
      "points=any(pair.field in POINT_FIELDS for pair in pairs)", "points=True",
      "tests/fem/test_vehicle_masses.py", "-k", "reduced_parts"),
    m("a point mass's skew gyroscopic entry not mirrored", "fem/assembly.py",
      "                block[:, element, first + integral.b, first + integral.a] -= value",
      "                pass",
      "tests/fem/test_point_masses.py", "-k", "velocity_terms"),
    m("the slosh spring pushing the wall the wrong way", "fem/flight/tanks.py",
      "            A[:, :n, n:] = -(r.transpose(1, 2) * per[:, None, :])",
      "            A[:, :n, n:] = r.transpose(1, 2) * per[:, None, :]",
      "tests/fem/test_tanks.py", "-k", "two_body"),
    m("the liquid's weight spread over its column, not on the bottom",
      "fem/flight/coefficients.py",
      "        total = total + value * (x > tank.bottom)",
      "        total = total + value * np.clip((x - tank.bottom) / tank.length + 1, 0, 1)",
      "tests/fem/test_tanks.py", "-k", "axial_force_jumps"),
    m("the slosh mass's height without the bottom's pressure", "fem/flight/slosh.py",
      "    return (1 + e * e - 4 * e) / (1 - e * e)",
      "    return (1 + e * e - 2 * e) / (1 - e * e)",
      "tests/fem/test_slosh.py", "-k", "any_frequency"),
    m("poles named by the squared amplitude, not the kinetic energy", "fem/flight/margins.py",
      "    energy = (v.conj() * (m.M.to(v.dtype) @ v)).real.numpy()  # batch x n x 2n",
      "    energy = (v.abs() ** 2).numpy()  # batch x n x 2n",
      "tests/fem/test_tanks.py", "-k", "loop_sees"),
    m("the reduced open loop without the tanks' coordinates", "fem/flight/solver.py",
      "            reduced = augment(self.vehicle, state, reduced, self.flight.basis(sets))[0]",
      "            pass",
      "tests/fem/test_tanks.py", "-k", "both_routes_agree"),
    m("a tank's own flow kept in the vehicle's mass", "fem/flight/trajectory.py",
      "        mass = _per(fleet.rows(\"mass\"), col) - burned - self._drained(t, col)",
      "        mass = _per(fleet.rows(\"mass\"), col) - burned",
      "tests/fem/test_tanks.py", "-k", "make_the_vehicle"),
    m("the widening's starts not thinned by the regions found", "uq/automatic.py",
      "        pool = uncovered(pool[1:], points)", "        pool = pool[1:]",
      "tests/uq/test_automatic.py", "-k", "own_start"),
    m("auto's budget left unspent after the pilot", "uq/automatic.py",
      "    elif remaining >= 250:  # the rest of the budget buys precision: the same density on",
      "    elif False:  # the rest of the budget buys precision: the same density on",
      "tests/uq/test_automatic.py", "-k", "five_times"),
    m("auto's target_cov never stops the sampling", "uq/automatic.py",
      "    if target_cov is not None and cov is not None and cov <= target_cov:",
      "    if False:",
      "tests/uq/test_automatic.py", "-k", "target_cov"),
    m("a failure region no point covers left unsaid", "uq/automatic.py",
      "    if missed.shape[0]:  # a region no point covers: said, and the check's interval held",
      "    if False:  # a region no point covers: said, and the check's interval held",
      "tests/uq/test_automatic.py", "-k", "said_and"),
    m("no SLSQP where HL-RF oscillates", "uq/form.py",
      "if rejected == FALLBACK_AFTER and not g.has_gradient:",
      "if rejected == -1 and not g.has_gradient:",
      "tests/uq/test_form.py", "-k", "150_calls"),
    m("subset simulation's interval from the independent levels' CoV", "uq/simulation.py",
      'return Estimate("subset", float(p), lognormal_interval(float(p), bound), cov,',
      'return Estimate("subset", float(p), lognormal_interval(float(p), cov), cov,',
      "tests/uq/test_mixture.py", "-k", "cover_the_truth"),
    m("the lognormal interval centred on the estimate, not its median", "uq/rare_events.py",
      "    median = p / np.sqrt(1 + cov**2)\n", "    median = p\n",
      "tests/uq/test_mixture.py", "-k", "lognormal_interval"),
    m("importance sampling at one design point without its warning", "uq/failure_probability.py",
      "    if others:\n        details[\"warning\"]", "    if False:\n        details[\"warning\"]",
      "tests/uq/test_automatic.py", "-k", "warns"),
    m("the mixture's weights without their density", "uq/mixture.py",
      "return u, np.exp(_log_phi(u) - mixture.log_density(u))",
      "return u, np.exp(_log_phi(u) * 0.0)",
      "tests/uq/test_mixture.py", "-k", "covers_every_design_point"),
    m("the report's prior probability from the posterior campaign",
      "workflows/reports/calibration_report.py",
      'section["prior"] = probability(prior, config.m_req)',
      'section["prior"] = probability(results, config.m_req)',
      "tests/workflows/test_calibration.py", "-k", "posterior_campaign_is_reported"),
    m("the continuation's gradient divided by the branch's own slope, not its rate",
      "fem/flight/beyond_end.py",
      "march.grid[:, -1], rate=rate,\n"
      "                                   **kwargs) if gradient else None)",
      "march.grid[:, -1],\n                                   **kwargs) if gradient else None)",
      "tests/fem/test_beyond_end.py", "-k", "gradient_is"),
    m("the continuation led by a closed loop's neutral eigenvalue", "fem/flight/beyond_end.py",
      "moving = ~march.rigid[row] & (np.abs(values) > RIGID_SIGMA_TOL * march.omega1[row])",
      "moving = ~march.rigid[row]",
      "tests/fem/test_beyond_end.py", "-k", "lacking_at_the_end"),
    m("a censored onset counted at the sweep's end in the limit state",
      "workflows/studies/limit_states.py",
      "    onset[continued] = r[beyond_column(branch=branch)].to_numpy(float)[continued]\n",
      "",
      "tests/workflows/test_limit_states.py", "-k", "closed_loop_stable"),
    m("a branch's continuation taken over every eigenvalue, not the branch's own",
      "fem/flight/beyond_end.py", "            moving &= march.mode[row] == mode\n", "",
      "tests/fem/test_beyond_end.py", "-k", "each_censored_branch"),
    # -- round three (issue 41): each place with a reference the bug cannot also move ----
    m("the closed loop's damping from the loop's feedthrough dropped", "fem/feedback.py",
      "    damping = m.C - GD @ block.S_v", "    damping = m.C + 0 * GD @ block.S_v",
      "tests/fem/test_control.py", "-k", "heavy_nozzle"),
    m("a notch's zero and pole damping swapped", "fem/flight/control.py",
      '(one, 2 * v["zeta_zero"] * w, w * w, 2 * v["zeta_pole"] * w, w * w)',
      '(one, 2 * v["zeta_pole"] * w, w * w, 2 * v["zeta_zero"] * w, w * w)',
      "tests/fem/test_control.py", "-k", "own_frequencies"),
    m("the disk margin's phase from alpha, not its half", "fem/flight/margins.py",
      "np.degrees(2 * np.arctan(alpha / 2))", "np.degrees(2 * np.arctan(alpha))",
      "tests/fem/test_control.py", "-k", "python_control"),
    m("a slope node at the grid point before it, not interpolated",
      "fem/flight/margin_studies.py",
      "stations = x[cross] - f[cross] * (x[cross + 1] - x[cross]) / (f[cross + 1] - f[cross])",
      "stations = x[cross] + 0 * f[cross] * (x[cross + 1] - x[cross])",
      "tests/fem/test_control.py", "-k", "slope_nodes_are"),
    m("auto's coverage by the sample's norm, not its projection", "uq/automatic.py",
      "reach = (failing @ (P / beta[:, None]).T) / beta[None]",
      "reach = np.linalg.norm(failing, axis=1)[:, None] / beta[None]",
      "tests/uq/test_automatic.py", "-k", "projection"),
    m("a vehicle path's gradient step absolute, not relative", "fem/flight/gradient.py",
      "return REL_STEP * np.where(value > 0, value, 1.0)",
      "return REL_STEP * np.ones_like(value)",
      "tests/fem/test_gradient.py", "-k", "own_magnitude"),
    m("the folded inference's second layer scaled as the first", "surrogates/inference.py",
      'out = {"w1": -2 * w["w1"], "b1": -2 * w["b1"],\n           "w2": -4 * w["w2"]',
      'out = {"w1": -2 * w["w1"], "b1": -2 * w["b1"],\n           "w2": -2 * w["w2"]',
      "tests/surrogates/test_ensemble.py"),
    m("the folded inference's output layer without its constant", "surrogates/inference.py",
      '"b3": w["b3"] - colsum(w["w3"])', '"b3": w["b3"] + 0 * colsum(w["w3"])',
      "tests/surrogates/test_ensemble.py"),
    m("the margins' modal sum with the imaginary part's cross term flipped",
      "fem/flight/margins.py", "gr @ ci[b] + gi @ cr[b]", "gr @ ci[b] - gi @ cr[b]",
      "tests/fem/test_control.py", "-k", "python_control"),
    m("the margins' partial fractions without the pole's own term", "fem/flight/margins.py",
      "return self.r2.sum(1), (p * self.r2).sum(1), self.r0 + p * p * self.r2",
      "return self.r2.sum(1), 0 * (p * self.r2).sum(1), self.r0 + p * p * self.r2",
      "tests/fem/test_control.py", "-k", "heavy_nozzle_is"),
    m("the left residual at lambda instead of its conjugate", "fem/flight/reduced.py",
      "s += power[matrix].conj()[:, None]", "s += power[matrix][:, None]",
      "tests/fem/test_reduced_flight.py"),
    m("the left residual from the couplings' untransposed half", "fem/flight/reduced.py",
      "right[:, k:, 2], right[:, k:, 3] = yl.real, yl.imag",
      "right[:, :k, 2], right[:, :k, 3] = yl.real, yl.imag",
      "tests/fem/test_reduced_flight.py"),
]


def restore() -> None:
    """Copy every backed-up file back (after a run, or a run that was killed)."""
    if not BACKUP.is_dir():
        return
    for saved in BACKUP.rglob("*"):
        if saved.is_file():
            shutil.copy2(saved, ROOT / saved.relative_to(BACKUP))
    shutil.rmtree(BACKUP)


def apply(mutation: Mutation) -> None:
    for file, old, new in mutation.edits:
        path = ROOT / file
        text = path.read_text()
        if text.count(old) != 1:
            raise SystemExit(f"mutation {mutation.name!r}: the snippet occurs "
                             f"{text.count(old)} times in {file}; update scripts/mutate.py")
        saved = BACKUP / file
        if not saved.exists():
            saved.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, saved)
        path.write_text(text.replace(old, new))


def run_tests(tests: tuple[str, ...], timeout: int) -> tuple[bool, float]:
    """Whether the tests pass, and the seconds they took."""
    start = time.perf_counter()
    try:
        # slow tests too (the default suite leaves them out); none selected is an error
        # of the list, never a kill
        out = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p",
                              "no:cacheprovider", "-m", "slow or not slow", *tests], cwd=ROOT,
                             capture_output=True, timeout=timeout,
                             env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
        if out.returncode == 5:
            raise SystemExit(f"mutate: no test selected by {' '.join(tests)}")
        passed = out.returncode == 0
    except subprocess.TimeoutExpired:
        passed = False  # a hang is caught too
    return passed, time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="names (substrings) to run")
    parser.add_argument("--list", action="store_true", help="list the mutations and stop")
    parser.add_argument("--timeout", type=int, default=900, help="seconds per test run")
    args = parser.parse_args()
    chosen = [mu for mu in MUTATIONS
              if not args.only or any(o in mu.name for o in args.only)]
    if args.list:
        for mu in chosen:
            print(f"{mu.name:<72} {' '.join(mu.tests)}")
        return 0
    restore()  # a killed earlier run left its backups
    signal.signal(signal.SIGTERM, lambda *_: (restore(), sys.exit(143)))
    started = time.perf_counter()
    # every selection of tests must pass on the unmutated tree, or a "kill" means nothing
    for tests in dict.fromkeys(mu.tests for mu in chosen):
        passed, _ = run_tests(tests, args.timeout)
        if not passed:
            raise SystemExit(f"the unmutated tree fails {' '.join(tests)}: fix that first")
    rows = []
    for mu in chosen:
        try:
            apply(mu)
            passed, seconds = run_tests(mu.tests, args.timeout)
        finally:
            restore()
        rows.append((mu.name, not passed, seconds))
        if not args.json:
            print(f"{'killed' if not passed else 'SURVIVED':<9} {seconds:6.1f} s  {mu.name}",
                  flush=True)
    survived = [name for name, killed, _ in rows if not killed]
    result = {"mutations": len(rows), "killed": len(rows) - len(survived), "survived": survived,
              "seconds": time.perf_counter() - started}
    if not args.json:
        print(f"{result['killed']} of {result['mutations']} mutations caught"
              + (f"; survived: {', '.join(survived)}" if survived else ""))
    print(json.dumps(result))
    return 0 if not survived else 1


if __name__ == "__main__":
    sys.exit(main())
