"""Evaluation and comparison of translators and multi-style policies (paper 5.1-5.3, appendix D).

* :mod:`~lcmsp.evaluation.alignment` - translations against the labels (Table 2, Figures 11, 12);
* :mod:`~lcmsp.evaluation.execution` - a policy under translated styles (Table 2, Figures 4, 5);
* :mod:`~lcmsp.evaluation.style_eval` - a policy under given styles (Tables 3, 11, 12, Figure 13);
* :mod:`~lcmsp.evaluation.metrics` - episode stats to metrics and Table 10 verdicts;
* :mod:`~lcmsp.evaluation.episodes` and :mod:`~lcmsp.evaluation.workers` - playing episodes, in parallel;
* :mod:`~lcmsp.evaluation.report` and :mod:`~lcmsp.evaluation.plots` - the report folder;
* :mod:`~lcmsp.evaluation.replay` - GIF / MP4 replays (Figure 6);
* :mod:`~lcmsp.evaluation.studies` - a study end to end (what ``lcmsp evaluate`` and ``lcmsp compare`` run).

Importing this package imports no simulator; environments are made when episodes run.
"""

from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRecord, EpisodeRunner, RunConfig
from lcmsp.evaluation.report import Results, load_results, save_results, write_report
from lcmsp.evaluation.studies import STUDIES, StudyConfig, run_study

__all__ = [
    "STUDIES", "EpisodeJob", "EpisodeRecord", "EpisodeRunner", "Results", "RunConfig", "StudyConfig",
    "load_results", "run_study", "save_results", "write_report",
]
