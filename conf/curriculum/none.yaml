defaults:
  - /schema_curriculum@_here_
  - _self_
# No training aid: the prober trains in the env it is evaluated in (the schema's defaults, isli/config.py).
