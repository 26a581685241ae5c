"""The harness: a config's matrix scenario x scheme x solver, run and stored.

- :mod:`~voabench.harness.plan`: the runs of an experiment, grouped into independent jobs;
- :mod:`~voabench.harness.scene`: a scenario's robot, path, builder and initial state;
- :mod:`~voabench.harness.execute`: one job run, every failure recorded, never raised;
- :mod:`~voabench.harness.store`: atomic part files per run, resume, the assembled tables;
- :mod:`~voabench.harness.runner`: serial or process-pool execution with progress bars.
"""

from voabench.harness.plan import Job, RunSpec, plan
from voabench.harness.runner import Interrupted, run_experiment
from voabench.harness.scene import Scene, build_scene

__all__ = ["Interrupted", "Job", "RunSpec", "Scene", "build_scene", "plan", "run_experiment"]
