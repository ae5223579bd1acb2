defaults:
  - /schema_env@_here_
  - _self_
# The iSLI swarm, parameter set C: set A (docs/design.md "The swarm model"), a cohesive
# flock that reaches its goal, with the bounded push of docs/design.md "The contact model".
# Every value is the schema's (isli/env/config.py EnvConfig, derived from isli/env/params.py EnvParams with
# set C's r_p and push_cap); each value, its source and the reason for a chosen one: isli/env/PARAMS.md.
# env=isli_set_a is the paper's literal 1/d push (r_p 0.3, no cap); env=isli_strong_leader is set B.
