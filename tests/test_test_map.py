"""Every module with logic has its tests where a reader finds them: a test module named
after it (``tests/.../test_<name>.py``), or a line here naming the tests that cover it
and how. A new module without either fails this test."""

from pathlib import Path

from tests.test_layers import ROOT, modules

COVERED_BY = {  # module path -> (test files, how they cover it)
    "workflows/reports/design_report.py": (("tests/workflows/test_design.py",),
                                           "the page's numbers are the result's, its PNGs"),
    "workflows/studies/design_spec.py": (("tests/workflows/test_design.py",),
                                         "the study block's refusals"),
    "workflows/studies/design_plants.py": (("tests/workflows/test_design.py",),
                                           "a plant variable's plant, the start's score"),
    "workflows/studies/design_trials.py": (("tests/workflows/test_design.py",),
                                           "trials on a dask cluster, a study resumed"),
    "workflows/studies/design_scoring.py": (("tests/workflows/test_design.py",),
                                            "step requirements, the nominal constraint"),
    "fem/flight/transient/integrator.py": (("tests/fem/test_transient.py",),
                                           "order, energy, the adiabatic invariant"),
    "fem/flight/transient/schedule.py": (("tests/fem/test_transient.py",),
                                         "nodes halved, a held state, the refusals"),
    "fem/flight/transient/simulate.py": (("tests/fem/test_transient.py",),
                                         "expm, python-control, the frozen-time rate, a gust"),
    "fem/flight/ascent/pressure_profile.py": (("tests/fem/test_march.py",),
                                              "a tabulated profile's knots in the grid"),
    "fem/flight/studies/time_domain.py": (("tests/fem/test_time_margins.py",),
                                          "each time-domain margin against its frozen one"),
    "workflows/cli/simulate.py": (("tests/workflows/test_cli_simulate.py",),
                                  "the JSON, the CSV, the plot and the refusals"),
    "workflows/reports/transient_plots.py": (("tests/workflows/test_cli_simulate.py",),
                                             "the plot is a PNG"),
    "workflows/studies/design_run.py": (("tests/workflows/test_design.py",),
                                        "a known optimum, CR-826's case B, a study resumed"),
    "fem/matrices.py": (("tests/fem/test_assembly.py",), "the matrices every assembly returns"),
    "fem/element_system.py": (("tests/fem/test_assembly.py", "tests/fem/test_reduced_flight.py"),
                              "scattered, projected and applied against the full matrices"),
    "fem/flight/moved.py": (("tests/workflows/test_moved_paths.py",),
                            "every old path imports its new module with a warning"),
    "fem/flight/definition/control_spec.py": (("tests/test_schema.py",
                                               "tests/workflows/test_cli_control.py"),
                                              "the control block's validation and refusals"),
    "fem/flight/definition/stick.py": (("tests/fem/test_vehicle_masses.py",),
                                       "a stick table read back as its segments"),
    "fem/flight/loop/law.py": (("tests/fem/test_control.py", "tests/fem/test_databook.py"),
                               "the filters, delay and integrator against hand polynomials"),
    "fem/flight/loop/parts.py": (("tests/fem/test_control.py",),
                                 "the block against python-control's loop"),
    "fem/flight/loop/residues.py": (("tests/fem/test_margins.py", "tests/fem/test_control.py"),
                                    "the modal sum against python-control's response"),
    "fem/flight/loop/crossings.py": (("tests/fem/test_control.py",),
                                     "crossings to round-off, the nearest critical factors"),
    "fem/flight/loop/trajectory_margins.py": (("tests/fem/test_databook_export.py",
                                               "tests/workflows/test_cli_control.py"),
                                              "margins along trajectories, their minima"),
    "workflows/campaigns/stiffness_field.py": (("tests/workflows/test_vehicle_inputs.py",
                                                "tests/workflows/test_lifecycle.py"),
                                               "the field's inputs and stored form"),
    "workflows/reports/control_plots.py": (("tests/workflows/test_cli_control.py",),
                                           "every figure of lvstab margins is a PNG"),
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
    "fem/flight/loop/locus.py": (("tests/workflows/test_databook_cli.py",
                                  "tests/fem/test_cr826.py"),
                            "crossing gains against the margins and CR-826's figures"),
    "fem/flight/definition/aerodynamics.py": (("tests/fem/test_physics.py",
                                    "tests/fem/test_flight_conditions.py"),
                                   "slender-body slopes, nose drag, friction, cross flow by hand"),
    "fem/flight/definition/atmosphere.py": (("tests/fem/test_physics.py",),
                                            "against ambiance's table"),
    "uq/failure_probability.py": (("tests/uq/test_automatic.py",),
                                  "auto through it on every test function, is's warning"),
    "workflows/reports/calibration_report.py": (("tests/workflows/test_calibration.py",),
                                        "the section's counts against the campaigns' own; "
                                        "the page in a slow test"),
    "workflows/campaigns/modal_test.py": (("tests/workflows/test_calibration.py",),
                                "synthetic tests written and read back, every refusal"),
    "fem/flight/studies/checks.py": (("tests/fem/test_model_form.py", "tests/test_docs.py"),
                             "rigid-body eigenvalues and the validation checks"),
    "workflows/reports/control_report.py": (("tests/workflows/test_cli_control.py",),
                                    "the page of a controlled campaign, every number the "
                                    "summary's (slow), and its template rendered"),
    "workflows/reports/page.py": (("tests/workflows/test_campaign_report.py",),
                                 "every number on the page is the summary number"),
    "fem/flight/studies/margin_studies.py": (("tests/workflows/test_cli_control.py",),
                                     "lvstab margins: the design's requirements, the "
                                     "placement sweep, the frequency rule"),
    "fem/flight/studies/paper.py": (("tests/test_docs.py",), "the paper comparison the docs quote"),
    "fem/flight/ascent/parameters.py": (("tests/fem/test_onset.py", "tests/fem/test_gradient.py"),
                                 "every kernel call resolves its parameters"),
    "fem/flight/definition/propulsion.py": (("tests/fem/test_physics.py",),
                                            "the ideal nozzle by hand"),
    "fem/flight/ascent/reduced.py": (("tests/fem/test_reduced_flight.py",),
                              "the reduced route against the full one"),
    "fem/flight/definition/spec.py": (("tests/test_schema.py", "tests/fem/test_variants.py"),
                           "the vehicle file's validation and its paths"),
    "fem/flight/ascent/states.py": (("tests/fem/test_flight_conditions.py",
                              "tests/fem/test_onset.py"),
                             "flight states against hand values and the loop oracle"),
    "fem/flight/studies/sweep.py": (("tests/fem/test_terms_table.py",
                             "tests/workflows/test_cli_vehicle.py"),
                            "Mach and thrust sweeps, the terms table"),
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
