defaults:
  - isli
  - _self_
# Set B of docs/design.md, the strong-leader variant: a push on the leader moves the flock clearly, but
# the leader leads from the front (front-most guesser ~98%). Everything else as env=isli (set C's
# contact model); add env.r_p=0.3 env.push_cap=null for set B under the paper's push.
w_L: 25.0     # w_L, -; paper eq. (com_disp) (w_L > w_F), value chosen: set B, a dominant leader
K_La: 0.0     # K_La, 1/s; paper eq. (leader) law, value chosen: set B, no pull back to the followers
