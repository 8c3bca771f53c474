# How to run (hebbrun.engine.experiment.RunnerConfig documents every key and holds the defaults)
# None of these keys changes a number. A few worth knowing:
#   runner.loggers=[tensorboard,mlflow]   stream every episodes.csv / checkpoints.csv row to
#       TensorBoard (<run folder>/tensorboard/<arm>/r<repeat>) and MLflow (by default the
#       SQLite database <results_dir>/mlflow.db; runner.mlflow_uri=... for another store);
#       needs pip install 'hebbrun[track]'
#   runner.save_agents=all|none|N         final learner states kept in artifacts/ (N: the
#       first N repeats of each arm); protocol=evaluate and hebbrun.load_agent drive them
#   runner.progress_interval=60           seconds between progress lines outside a terminal
defaults:
  - default_schema
  - _self_
