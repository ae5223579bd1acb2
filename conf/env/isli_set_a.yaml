defaults:
  - isli
  - _self_
# Set A of docs/design.md: the paper's literal contact model, the unbounded 1/d push of eq. force_model.
# Everything else as set C (env=isli).
r_p: 0.3          # r_p, m; chosen: set A (docs/design.md)
push_cap: null    # the paper's unbounded push
