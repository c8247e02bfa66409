"""Studies: a base network swept over parameters, named outputs for every variant, Sobol' indices, on one machine or
a Dask cluster.

The layer between :mod:`~lineanalog.analysis` and :mod:`~lineanalog.plotting`: it may import every layer up to
analysis; plotting, reports and commands may import it.  Its optional dependencies (xarray, zarr, dask and
distributed, SALib, tqdm, h5netcdf: ``pip install lineanalog[study]``) are imported inside the functions that use
them, so ``import lineanalog.study`` stays as light as the rest.

=============================================  ====================================================================
:class:`Study`, :func:`read_study`             the study: network, parameters, sampling, outputs, analysis
                                               (:mod:`~lineanalog.study.spec`; the study file's format is there)
:class:`Parameter`                             a path into the network and its range or distribution
                                               (:mod:`~lineanalog.study.parameters`)
:class:`Sampling`                              grid, lhs, sobol, saltelli or rows (:mod:`~lineanalog.study.sampling`)
:class:`Output`                                an output defined by a Python callable; named outputs are strings
                                               (:mod:`~lineanalog.study.outputs`)
:func:`run_study`                              run it, serially or on Dask, in memory or into a Zarr / netCDF store
                                               (:mod:`~lineanalog.study.runner`, :mod:`~lineanalog.study.store`)
:func:`sobol_indices`                          first-order and total Sobol' indices of a scalar output
                                               (:mod:`~lineanalog.study.sensitivity`)
:func:`open_results`                           read the results back
:func:`solve_networks`                         many networks of one topology in one compiled call
                                               (:mod:`~lineanalog.study.batch`)
:func:`solve_variants`                         stiffness, area, length, blood and termination factors on one
                                               network, without a network per variant (run_study uses it where it
                                               can)
=============================================  ====================================================================

``lineanalog.run_study`` is this :func:`run_study` (``lineanalog.study`` is the package, so the function has its
own name there).
"""

from __future__ import annotations

from lineanalog.study.batch import BatchResult, solve_networks, solve_variants
from lineanalog.study.outputs import Output
from lineanalog.study.parameters import Parameter
from lineanalog.study.runner import run, run_study
from lineanalog.study.sampling import Sampling
from lineanalog.study.sensitivity import SobolIndices, sobol_indices
from lineanalog.study.spec import Analysis, Sensitivity, Study, parse_study, read_study
from lineanalog.study.store import open_results

__all__ = ["Study", "Parameter", "Sampling", "Analysis", "Sensitivity", "Output", "read_study", "parse_study",
           "run_study", "run", "sobol_indices", "SobolIndices", "open_results", "solve_networks", "solve_variants",
           "BatchResult"]
