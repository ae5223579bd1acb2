"""The four graph encoders compared in the paper (sim_experiments.tex), each Graph -> g_k of width d_model.

All act on any leading batch dims (e.g. (T, B)) and any N: the graph arrays are (..., N+1, ...).
  ds         DS on the raw nodes + globals (ignores the edges)
  gat_ds     GAT, then DS
  gat_ds_rn  GAT, then g_DS + g_RN (added: the paper's failing baseline)
  tgr        GAT, then g_GR = g_DS * sigmoid(g_RN), g_TGR = g_GR (+) T2V(k)   (policy.tex, TGR forward pass)
"""
from __future__ import annotations

import jax.numpy as jnp
from flax import linen as nn

from isli.env.types import Graph
from isli.models.config import ENCODER_NAMES
from isli.models.deepsets import DeepSets
from isli.models.gat import GAT
from isli.models.masking import node_inputs
from isli.models.relation_net import RelationNet
from isli.models.time2vec import Time2Vec


class _GraphEncoder(nn.Module):
    """Shared fields. Subclasses: obs Graph with leaves (..., N+1, ...) -> g (..., d_model)."""

    d_model: int
    hidden: int
    gat_heads: int
    t2v_dim: int

    @nn.nowrap
    def gat_nodes(self, obs: Graph) -> jnp.ndarray:
        """H' = GAT(embed(H), S, R): (..., M, hidden). Call from inside a compact __call__."""
        h = nn.Dense(self.hidden, name="embed")(node_inputs(obs.nodes, obs.node_mask))
        return GAT(self.hidden, self.gat_heads, name="gat")(h, obs.edges, obs.node_mask)


class DSEncoder(_GraphEncoder):
    """g = W DS(H, globals)  (baseline "DS")."""

    @nn.compact
    def __call__(self, obs: Graph) -> jnp.ndarray:
        x = node_inputs(obs.nodes, obs.node_mask)
        g_DS = DeepSets(self.hidden, name="ds")(x, obs.node_mask, obs.globals)
        return nn.Dense(self.d_model, name="proj")(g_DS)


class GATDSEncoder(_GraphEncoder):
    """g = W DS(GAT(H, S, R), globals)  (baseline "GAT+DS")."""

    @nn.compact
    def __call__(self, obs: Graph) -> jnp.ndarray:
        h = self.gat_nodes(obs)
        g_DS = DeepSets(self.hidden, name="ds")(h, obs.node_mask, obs.globals)
        return nn.Dense(self.d_model, name="proj")(g_DS)


class GATDSRNEncoder(_GraphEncoder):
    """g = W (g_DS + g_RN)  (baseline "GAT+(DS+RN)", the two readouts added)."""

    @nn.compact
    def __call__(self, obs: Graph) -> jnp.ndarray:
        h = self.gat_nodes(obs)
        g_DS = DeepSets(self.hidden, name="ds")(h, obs.node_mask, obs.globals)
        g_RN = RelationNet(self.hidden, name="rn")(h, obs.edges, obs.node_mask)
        return nn.Dense(self.d_model, name="proj")(g_DS + g_RN)


class TGREncoder(_GraphEncoder):
    """Timed Graph Relationformer (policy.tex, eqs. of the TGR forward pass):

        H' = GAT(H, S, R);  g_DS = DS(H');  g_RN = RN(H', S, R)
        g_GR = g_DS * sigmoid(g_RN);  g_TGR = g_GR (+) W_t T2V(k);  g = W g_TGR
    W_t projects T2V(k) to the width of g_GR ("projects it into a vector of the same dimension").
    """

    @nn.compact
    def __call__(self, obs: Graph) -> jnp.ndarray:
        h = self.gat_nodes(obs)
        g_DS = DeepSets(self.hidden, name="ds")(h, obs.node_mask, obs.globals)
        g_RN = RelationNet(self.hidden, name="rn")(h, obs.edges, obs.node_mask)
        g_GR = g_DS * nn.sigmoid(g_RN)
        t = nn.Dense(self.hidden, name="t2v_proj")(Time2Vec(self.t2v_dim, name="t2v")(obs.k))
        g_TGR = jnp.concatenate([g_GR, t], axis=-1)
        return nn.Dense(self.d_model, name="proj")(g_TGR)


ENCODERS: dict[str, type[_GraphEncoder]] = {
    "ds": DSEncoder,
    "gat_ds": GATDSEncoder,
    "gat_ds_rn": GATDSRNEncoder,
    "tgr": TGREncoder,
}
assert tuple(ENCODERS) == ENCODER_NAMES


def get_encoder(name: str) -> type[_GraphEncoder]:
    """The encoder class registered under `name`; ValueError listing the allowed names otherwise."""
    if name not in ENCODERS:
        raise ValueError(f"unknown encoder {name!r}; allowed: {', '.join(ENCODERS)}")
    return ENCODERS[name]
