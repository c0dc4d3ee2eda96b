"""A design study's trials (docs/design.md): each design scored on the frozen plants
(:func:`objective`), run here on ``jobs`` threads, or on a dask cluster's workers
(:func:`run_on`): every worker freezes the plants of the same samples once and draws
its trials from the same optuna storage, which a study's total number of trials
bounds (``MaxTrialsCallback``) wherever they ran.
"""

import os
import sys
import time

from workflows.studies.design import Study

STUDY_NAME = "design"


def open_study(storage: str, seed: int):
    """The study's optuna study in ``storage`` (made, or loaded to resume), TPE seeded."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.create_study(study_name=STUDY_NAME, storage=storage, direction="maximize",
                               sampler=optuna.samplers.TPESampler(seed=seed),
                               load_if_exists=True)


def objective(study: Study, prepared):
    """The function optuna maximises: a trial's design (:func:`_suggest`) scored on the
    prepared plants (:func:`evaluate`), its numbers kept as the trial's attributes (and
    the nominal margins as its constraint)."""
    from workflows.studies.design_scoring import (
        _design,
        _objective_value,
        _plant_values,
        _suggest,
        evaluate,
    )

    block = study.block

    def score_trial(trial) -> float:
        params = _suggest(trial, block)
        values, control, _ = _design(study, prepared.vehicle, params)
        s = evaluate(study, prepared.plants(_plant_values(study, params)), values, control)
        trial.set_user_attr("p_pass", s["p_pass"])
        trial.set_user_attr("quantile", s["quantile"])
        trial.set_user_attr("events", s["events"])
        trial.set_user_attr("process", os.getpid())  # where it ran: here or a worker
        if block.nominal_margins:  # constrained TPE: feasible where <= 0
            trial.set_user_attr("constraint", s["constraint"])
            trial.set_constraint("nominal_margins", s["constraint"])
        return _objective_value(s, study)

    return score_trial


def completed(opt) -> list:
    import optuna

    return [t for t in opt.trials if t.state == optuna.trial.TrialState.COMPLETE]


def run_here(study: Study, prepared, opt, left: int, progress: bool) -> None:
    """``left`` trials in this process, ``study.block.jobs`` of them at once on threads
    (each design's arithmetic on one thread)."""
    import optuna
    from tqdm import tqdm

    from lvstab.threads import one_thread

    bar = tqdm(total=left, desc="designs", file=sys.stderr, disable=not progress)
    run = objective(study, prepared)
    waiting = len(opt.get_trials(states=(optuna.trial.TrialState.WAITING,)))
    with one_thread():
        if waiting and study.block.jobs > 1:  # enqueued trials one at a time: threads
            first = min(waiting, left)         # popping the same one from SQLite race
            opt.optimize(run, n_trials=first, callbacks=[lambda s, t: bar.update(1)])
            left -= first
        if left:
            opt.optimize(run, n_trials=left, n_jobs=study.block.jobs,
                         callbacks=[lambda s, t: bar.update(1)])
    bar.close()


def worker_trials(study: Study, storage: str, total: int, seed: int) -> int:
    """On a dask worker: freeze the study's plants, then run trials from ``storage``
    until it holds ``total`` complete ones; the number this worker ran."""
    import optuna

    from lvstab.threads import one_thread
    from workflows.studies.design_scoring import prepare

    prepared = prepare(study, progress=False)
    opt = open_study(storage, seed)
    before = len(completed(opt))
    with one_thread():
        opt.optimize(objective(study, prepared), n_trials=max(0, total - before),
                     callbacks=[optuna.study.MaxTrialsCallback(
                         total, states=(optuna.trial.TrialState.COMPLETE,))])
    return len(completed(opt)) - before


def run_on(client, study: Study, storage: str, total: int, left: int,
           progress: bool) -> None:
    """The trials left on the cluster of ``client``: one task per worker, each with its
    own TPE seed, sharing ``storage`` (a file every worker reaches, or a database URL);
    progress from the storage's count."""
    from distributed import wait
    from tqdm import tqdm

    workers = max(1, len(client.scheduler_info().get("workers", {})))
    futures = [client.submit(worker_trials, study, storage, total, study.block.seed + 1 + i,
                             pure=False) for i in range(workers)]
    bar = tqdm(total=left, desc=f"designs on {workers} workers", file=sys.stderr,
               disable=not progress)
    opt = open_study(storage, study.block.seed)
    start = len(completed(opt))
    while not all(f.done() for f in futures):
        time.sleep(1.0)
        bar.n = min(left, len(completed(opt)) - start)
        bar.refresh()
    wait(futures)
    for f in futures:
        f.result()  # a worker's error, raised here
    bar.n = min(left, len(completed(opt)) - start)
    bar.close()
