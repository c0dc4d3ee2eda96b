"""Every module with logic has its tests where a reader finds them: a test module named
after it (``tests/.../test_<name>.py``), or a line here naming the tests that cover it
and how. A new module without either fails this test."""

from pathlib import Path

from tests.test_layers import ROOT, modules

COVERED_BY = {  # module path -> (test files, how they cover it)
    "lvstab/threads.py": (("tests/surrogates/test_model.py",),
                          "training under 1 and 2 threads: the same weights, the caller's "
                          "thread count given back"),
    "fem/flight/databook/spec.py": (("tests/fem/test_databook.py", "tests/test_docs.py"),
                                    "conventions, units, every refusal; the page's block"),
    "fem/flight/databook/units.py": (("tests/fem/test_databook.py",),
                                     "US against SI, a unit of the other system refused"),
    "fem/flight/databook/plant.py": (("tests/fem/test_databook.py", "tests/fem/test_cr826.py"),
                                     "the closed loop against hand polynomials; CR-826's A"),
    "fem/flight/databook/studies.py": (("tests/workflows/test_databook_cli.py",
                                        "tests/fem/test_cr826.py"),
                                       "margins, rule, locus of the CR-826 cases"),
    "fem/flight/databook/export.py": (("tests/fem/test_databook_export.py",),
                                      "a vehicle's book read back: its reduced route's margins"),
    "fem/flight/locus.py": (("tests/workflows/test_databook_cli.py", "tests/fem/test_cr826.py"),
                            "crossing gains against the margins and CR-826's figures"),
    "fem/flight/responses.py": (("tests/fem/test_cr826.py",),
                                "the gust response against SciPy's step of Eq. (64)"),
    "fem/flight/aerodynamics.py": (("tests/fem/test_physics.py",
                                    "tests/fem/test_flight_conditions.py"),
                                   "slender-body slopes, nose drag, friction, cross flow by hand"),
    "fem/flight/atmosphere.py": (("tests/fem/test_physics.py",), "against ambiance's table"),
    "uq/failure_probability.py": (("tests/uq/test_automatic.py",),
                                  "auto through it on every test function, is's warning"),
    "workflows/reports/calibration_report.py": (("tests/workflows/test_calibration.py",),
                                        "the section's counts against the campaigns' own; "
                                        "the page in a slow test"),
    "workflows/campaigns/modal_test.py": (("tests/workflows/test_calibration.py",),
                                "synthetic tests written and read back, every refusal"),
    "fem/flight/checks.py": (("tests/fem/test_model_form.py", "tests/test_docs.py"),
                             "rigid-body eigenvalues and the validation checks"),
    "workflows/reports/control_report.py": (("tests/workflows/test_cli_control.py",),
                                    "the page of a controlled campaign, every number the "
                                    "summary's (slow), and its template rendered"),
    "workflows/reports/page.py": (("tests/workflows/test_campaign_report.py",),
                                 "every number on the page is the summary number"),
    "fem/flight/margins.py": (("tests/fem/test_control.py",),
                              "margins confirmed by the closed loop and against "
                              "python-control; a sensor at a slope node"),
    "fem/flight/margin_studies.py": (("tests/workflows/test_cli_control.py",),
                                     "lvstab margins: the design's requirements, the "
                                     "placement sweep, the frequency rule"),
    "fem/flight/paper.py": (("tests/test_docs.py",), "the paper comparison the docs quote"),
    "fem/flight/parameters.py": (("tests/fem/test_onset.py", "tests/fem/test_gradient.py"),
                                 "every kernel call resolves its parameters"),
    "fem/flight/propulsion.py": (("tests/fem/test_physics.py",), "the ideal nozzle by hand"),
    "fem/flight/reduced.py": (("tests/fem/test_reduced_flight.py",),
                              "the reduced route against the full one"),
    "fem/flight/spec.py": (("tests/test_schema.py", "tests/fem/test_variants.py"),
                           "the vehicle file's validation and its paths"),
    "fem/flight/states.py": (("tests/fem/test_flight_conditions.py",
                              "tests/fem/test_onset.py"),
                             "flight states against hand values and the loop oracle"),
    "fem/flight/sweep.py": (("tests/fem/test_terms_table.py",
                             "tests/workflows/test_cli_vehicle.py"),
                            "Mach and thrust sweeps, the terms table"),
    "fem/mesh.py": (("tests/fem/test_assembly.py", "tests/fem/test_eigen.py"),
                    "h-p meshes under the assembly and the eigen solution"),
    "fem/modes.py": (("tests/fem/test_eigen.py",), "stationary modes of free-free beams"),
    "fem/quadrature.py": (("tests/test_doctests.py", "tests/fem/test_assembly.py"),
                          "its doctest; exact integration of the element polynomials"),
    "fem/terms.py": (("tests/fem/test_terms_table.py", "tests/fem/test_assembly.py"),
                     "the term table against the loop oracle"),
    "lvstab/errors.py": (("tests/workflows/test_cli_options.py",),
                         "one-line errors with exit code 2"),
    "lvstab/storage.py": (("tests/workflows/test_integrity.py", "tests/test_schema.py"),
                          "atomic writes, the one-writer lock, digests"),
    "surrogates/baselines.py": (("tests/surrogates/test_model.py",),
                                "the quadratic surface and the GP beside the network"),
    "surrogates/inference.py": (("tests/surrogates/test_ensemble.py",),
                                "NumPy inference against the PyTorch forward"),
    "surrogates/metrics.py": (("tests/surrogates/test_model.py",),
                              "the training report's metrics"),
    "surrogates/training.py": (("tests/surrogates/test_model.py",),
                               "accuracy, calibration, widths, determinism"),
    "uq/distributions.py": (("tests/uq/test_space.py", "tests/uq/test_sampling.py"),
                            "marginals through the input space"),
    "uq/sensitivity.py": (("tests/uq/test_reliability.py",),
                          "Sobol indices of a linear model, exact"),
    "workflows/campaign.py": (("tests/workflows/test_moved_paths.py",), "the old path re-exports"),
    "workflows/config.py": (("tests/workflows/test_moved_paths.py",), "the old path re-exports"),
    "workflows/openturns.py": (("tests/workflows/test_moved_paths.py",),
                               "the old path re-exports"),
    "workflows/cli/campaign.py": (("tests/workflows/test_lifecycle.py",
                                   "tests/workflows/test_json_outputs.py"),
                                  "campaign run, resume, status and summary end to end"),
    "workflows/cli/report.py": (("tests/workflows/test_campaign_report.py",),
                                "lvstab report end to end"),
    "workflows/cli/serve.py": (("tests/workflows/test_umbridge_server.py",),
                               "lvstab serve as its own process"),
    "workflows/cli/cases.py": (("tests/workflows/test_cli.py",),
                               "the case commands end to end (subprocess)"),
    "workflows/cli/options.py": (("tests/workflows/test_cli_options.py",),
                                 "option parsing and refusals"),
    "workflows/cli/surrogate.py": (("tests/workflows/test_cli_surrogate.py",),
                                   "the surrogate commands end to end (subprocess)"),
    "workflows/campaigns/columns.py": (("tests/workflows/test_lifecycle.py",),
                             "the parts' columns as stored"),
    "workflows/campaigns/config.py": (("tests/workflows/test_lifecycle.py",
                             "tests/workflows/test_vehicle_inputs.py", "tests/test_docs.py"),
                            "campaign files, their binding and hashes"),
    "workflows/campaigns/directory.py": (("tests/workflows/test_integrity.py",
                                "tests/workflows/test_lifecycle.py"),
                               "opening, checking and refusing campaign directories"),
    "workflows/campaigns/evaluate.py": (("tests/workflows/test_lifecycle.py",),
                              "a chunk recomputed against its stored part"),
    "workflows/campaigns/manifest.py": (("tests/workflows/test_integrity.py",),
                              "status, records and damage of every kind"),
    "workflows/reports/plots.py": (("tests/workflows/test_campaign_report.py",),
                           "every figure of the report is a PNG"),
    "workflows/campaigns/recovery.py": (("tests/workflows/test_integrity.py",),
                              "every kind of damage repaired to the undamaged results"),
    "workflows/campaigns/seeds.py": (("tests/workflows/test_surrogate_jobs.py",),
                           "streams by name: another root seed, another split"),
}


def modules_with_logic() -> list[str]:
    """The packages' modules (the layer test's walk) but ``__init__`` and ``__main__``."""
    return [path.relative_to(ROOT).as_posix() for _, path in modules()
            if path.name not in ("__init__.py", "__main__.py")]


def named() -> set[str]:
    """The module names the test modules are named after."""
    return {p.stem.removeprefix("test_") for p in (ROOT / "tests").rglob("test_*.py")}


def test_every_module_has_its_tests_named():
    own = named()
    unmapped = [m for m in modules_with_logic() if Path(m).stem not in own and m not in COVERED_BY]
    assert not unmapped, f"no test module named after these, and no line in COVERED_BY: {unmapped}"


def test_the_map_names_existing_files_and_only_modules_that_need_it():
    own = named()
    for module, (files, how) in COVERED_BY.items():
        assert (ROOT / module).is_file(), module
        assert Path(module).stem not in own, f"{module} has its own test module now"
        assert files and how and all((ROOT / f).is_file() for f in files), module
