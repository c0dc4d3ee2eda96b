"""First and total order Sobol indices of the onset Mach, on the surrogate (SALib).

Saltelli's sampling on the unit cube, mapped through each parameter's marginal
(the indices assume independent inputs: with a correlation matrix in the campaign
they describe the independent version of it), ``sobol.analyze`` with its bootstrap
confidence intervals.
"""

import numpy as np
import pandas as pd
from SALib.analyze import sobol
from SALib.sample import sobol as sobol_sample


def sobol_indices(model, config, *, n: int = 8192, seed: int = 3, resamples: int = 500
                  ) -> dict:
    """``{name: {"S1", "S1_conf", "ST", "ST_conf"}}`` (conf: 95 % half-widths)."""
    names = list(config.names)
    problem = {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}
    u = sobol_sample.sample(problem, n, calc_second_order=False, seed=seed)
    u = np.clip(u, 1e-12, 1 - 1e-12)
    x = np.column_stack([d.frozen().ppf(u[:, j])
                         for j, d in enumerate(config.parameters.values())])
    y = model.predict(pd.DataFrame(x, columns=names))["onset_mean"].to_numpy()
    result = sobol.analyze(problem, y, calc_second_order=False, num_resamples=resamples,
                           conf_level=0.95, seed=seed)
    return {name: {"S1": float(result["S1"][j]), "S1_conf": float(result["S1_conf"][j]),
                   "ST": float(result["ST"][j]), "ST_conf": float(result["ST_conf"][j])}
            for j, name in enumerate(names)}
