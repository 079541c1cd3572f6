"""Sensitivity studies: how the manoeuvre and its cost depend on the encounter and the vehicles.

A :class:`Study` is a base encounter, :class:`Parameter` s (each sets one quantity over a grid or a
distribution within bounds) and a :class:`Sampler`. :func:`run_study` solves every sample — in this
process, on a local process pool or on a Dask cluster — and writes the results in chunk files as
they come (atomically, each recorded with its sha256 in the manifest), so that a crash loses at most
the chunks in flight and a rerun resumes where it stopped, solving again any chunk that does not check
out. SIGINT and SIGTERM stop a run keeping its finished chunks (:class:`StudyInterrupted`); worker
processes that die are replaced, a lost Dask scheduler ends the run (:class:`StudyError`).
:func:`local_cluster` starts Dask workers configured for the solves. :func:`load_results` reads the
chunks back as one pandas DataFrame (a damaged chunk: :class:`ChunkError`);
:func:`sobol_indices` and :func:`morris_indices` (SALib) and :func:`plot_scatter` / :func:`plot_indices` analyse them.
:func:`load_study` reads a study file; :func:`study_main` is what ``deconflict study`` runs.

Targets (what a parameter sets; SI units, degrees where the name ends in ``_deg``)::

    d_min                                  the permitted distance
    pair.<bearing_deg|distance|course1_deg|speed1|course2_deg|speed2>
                                           UAVs 0 and 1 in the paper's relative form (UAV 1 moves)
    uav[<i|name>].<x|y|course_deg|speed>   one UAV
    vehicle.<field>                        every UAV's vehicle; uav[<i|name>].vehicle.<field> one UAV's
                                           (min_speed, max_speed, max_turn_rate_deg_s, turn_lag,
                                           max_accel, and the braking law's mass, mu, v_p)
    zone[<i|name>].<x|y|radius>            a keep-out zone

Result columns: ``sample``, ``seed``, one per parameter; ``status`` (a :class:`~deconflict_opt.Status`
value, or ``invalid_input`` with the library's message as ``reason`` when it refused the sample's
quantities), ``reason``, ``objective``, ``min_separation`` (m, the closest pair as planned),
``clearance_ratio`` (pairs and keep-out zones, over their required distance), ``max_course_change_deg``,
``max_speed_change`` (m/s), ``time_loss`` (s, summed over the UAVs); per UAV ``<name>.course_change_deg``,
``.speed``, ``.speed_change``, ``.turn_onset``, ``.brake_onset``, ``.braking``, ``.time_loss``; then
``iterations``, ``starts``, ``solve_time`` and ``cpu_time`` (s, of the solve), ``build_time``,
``nlp_built``, ``pid`` (the worker process); with ``Study.verify``, ``verified`` and
``verified_separation`` (m, flown by the independent simulation).

Parameters are applied in their order. Determinism: the samples depend only on the study (its seed
above all); sample ``i`` carries the seed ``SeedSequence([seed, i])`` (the ``random`` sampler draws
it from that seed alone), so results do not depend on chunking, workers or order of completion.
The compiled NLPs are cached per process (:func:`deconflict_opt.optimiser.formulation.compiled`): every worker
builds each NLP structure once, not once per task (the ``nlp_built`` column shows where).

Needs the ``study`` extra (pandas, SALib, distributed, pyarrow, tqdm), imported only when used.
"""

from __future__ import annotations

from .analysis import morris_indices, plot_indices, plot_scatter, sobol_indices
from .engines import StudyError, StudyInterrupted, local_cluster
from .files import load_study, study_main, summary
from .run import BadChunk, ChunkError, StudyRun, load_results, run_study, solve_chunk
from .spec import Distribution, Parameter, Sampler, Study, sample_seed

__all__ = ["BadChunk", "ChunkError", "Distribution", "Parameter", "Sampler", "Study", "StudyError", "StudyInterrupted",
           "StudyRun", "load_results", "load_study", "local_cluster", "morris_indices", "plot_indices", "plot_scatter",
           "run_study", "sample_seed", "sobol_indices", "solve_chunk", "study_main", "summary"]
