"""Playing many episodes in parallel worker processes, with a progress bar.

Each worker process keeps one :class:`~lcmsp.evaluation.episodes.EpisodeRunner`
(its environments and policy) for all the jobs it gets. Workers are started
with ``spawn`` so that no simulator state is shared through ``fork``. Records
come back in job order whatever the number of workers.
"""

from __future__ import annotations

import multiprocessing
from typing import Sequence

from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRecord, EpisodeRunner, RunConfig

_RUNNER: EpisodeRunner | None = None


def _init_worker(config: RunConfig) -> None:
    global _RUNNER
    _RUNNER = EpisodeRunner(config)


def _play(job: EpisodeJob) -> EpisodeRecord:
    assert _RUNNER is not None, "worker not initialised"
    return _RUNNER.run(job)


def run_jobs(
    jobs: Sequence[EpisodeJob],
    config: RunConfig,
    workers: int = 1,
    progress: bool = True,
    description: str = "episodes",
) -> list[EpisodeRecord]:
    """Play every job; ``workers`` > 1 spreads them over that many processes."""
    from tqdm import tqdm

    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if not jobs:
        return []
    bar = tqdm(total=len(jobs), desc=description, unit="ep", disable=not progress)
    records: list[EpisodeRecord] = []
    try:
        if workers == 1 or len(jobs) == 1:
            runner = EpisodeRunner(config)
            try:
                for job in jobs:
                    records.append(runner.run(job))
                    bar.update()
            finally:
                runner.close()
        else:
            context = multiprocessing.get_context("spawn")
            with context.Pool(min(workers, len(jobs)), initializer=_init_worker, initargs=(config,)) as pool:
                for record in pool.imap_unordered(_play, jobs, chunksize=1):
                    records.append(record)
                    bar.update()
    finally:
        bar.close()
    return sorted(records, key=lambda record: record.job.index)
