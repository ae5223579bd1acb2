# The composition root of `python -m isli.evaluate +experiment=NAME run=RUN`. The typed schema is
# isli/evaluate/schema.py (EvaluateConfig): a misspelt key or a wrong type fails at composition.
# Eval experiments (experiments/*.yaml with an `eval:` node) state what they change.
defaults:
  - base_evaluate     # the typed schema (isli/evaluate/schema.py)
  - _self_

# Every value (run, output_root, progress, wait, compilation_cache and the whole `eval` node) and its reason is the
# schema's (isli/evaluate/schema.py); the env settings set_a and isli_strong_leader read conf/env/<overlay>.yaml.

hydra:
  run:
    dir: ${output_root}/hydra/eval/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
  sweep:
    dir: ${output_root}/hydra/eval-multirun/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
    subdir: ${hydra.job.num}
  job:
    name: evaluate      # the command's name (the entry point is isli/evaluate/__main__.py)
    chdir: false
  callbacks:
    sweep_summary:      # ends every multirun with a table of completed and failed jobs (reads run.json in each job folder)
      _target_: isli.runs.sweep_summary.SweepSummary
  help:                 # `python -m isli.evaluate --help`
    app_name: isli.evaluate
    template: |-
      python -m isli.evaluate run=RUN [+experiment=NAME] [KEY=VALUE ...] [--wait]

      Evaluates a trained prober: rolls out every prober of eval.probers in every env setting, fits the
      Bayesian KDE estimator of the leader on held-out episodes, and scores the posterior (accuracy with its
      Wilson interval, ECE, Brier, time to identification). Every learned number is printed beside chance,
      the oracle bound (the best of the oracles), the passive motion classifier and the paper's figure. The record
      lands in ${output_root}/evals/<experiment>-<hash>/ (episodes.parquet, accuracy.parquet, summary.json).

      Main overrides
        run=ID|PATH                      a run id in the index under output_root, or a run folder
                                         (the shipped prober: run=trained/runs/tgr-a81e9c31f3)
        +experiment=confidence_n19|confidence_n19_fast|generalization|disconnection|control_rate_5hz|baselines
        eval.episodes=K  eval.num_agents=[N,...]  eval.v_max=[V,...]  eval.seeds=[0,...]
        eval.probers=[learned,oracle_station,oracle_intercept,motion_classifier,...]  eval.env_settings=[isli,set_a,...]
        progress=false  output_root=DIR
        --wait                           wait for an eval record another process holds, instead of exiting 4
      python -m isli.evaluate.every (make evaluate) runs every experiment on the best TGR run.

      Exit codes: 0 done, 1 the evaluation failed (its record says why), 2 bad command line or config
      (nothing written), 3 a multirun in which some jobs failed, 4 the record is busy, 130 interrupted (Ctrl-C),
      143 terminated (SIGTERM).
