"""The deposit as a resistor network: nets, and the resistance between terminals.

Elements are nodes, contacts are conductances. A terminal (a touchpoint solid, a wiring stub:
where a finger or a wire meets the object) ties its elements into one node. The resistance
between two terminals of a net comes from the grounded Laplacian of the net (scipy's sparse
LU), ``R_ij = Z_ii + Z_jj − 2 Z_ij`` with Z its inverse at the terminals.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.sparse import coo_matrix, csc_matrix, diags
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from tpslice.deposit.beads import Contacts


def nets(count: int, contacts: Contacts) -> np.ndarray:
    """(count,) net label of each element: components of touching elements, 0, 1, …"""
    graph = coo_matrix((np.ones(len(contacts.a)), (contacts.a, contacts.b)),
                       shape=(count, count))
    return connected_components(graph, directed=False)[1]


def terminal_resistances(count: int, contacts: Contacts,
                         terminals: Sequence[np.ndarray]) -> np.ndarray:
    """Resistance between every pair of terminals.

    Parameters
    ----------
    count
        Number of elements.
    contacts
        Conductances between elements.
    terminals
        Per terminal, the indices of its elements (an element in several counts for the
        first).

    Returns
    -------
    np.ndarray
        (t, t) Ω; 0 on the diagonal, inf between terminals no conductor joins (or a terminal
        without elements).
    """
    t = len(terminals)
    node = np.arange(count)
    assigned = np.zeros(count, bool)
    for index, members in enumerate(terminals):
        free = members[~assigned[members]]
        node[free] = count + index
        assigned[free] = True
    used, node = np.unique(np.concatenate([node, count + np.arange(t)]), return_inverse=True)
    terminal_node = node[count:]
    node = node[:count]
    n = len(used)
    u, v = node[contacts.a], node[contacts.b]
    keep = u != v
    u, v, g = u[keep], v[keep], contacts.siemens[keep]
    adjacency = coo_matrix((g, (u, v)), shape=(n, n)).tocsr()
    adjacency = adjacency + adjacency.T
    labels = connected_components(adjacency, directed=False)[1]
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    resistance = np.full((t, t), np.inf)
    np.fill_diagonal(resistance, 0.0)
    has_elements = np.array([len(m) > 0 for m in terminals], bool)
    for label in np.unique(labels[terminal_node[has_elements]]):
        inside = np.flatnonzero(has_elements & (labels[terminal_node] == label))
        if len(inside) < 2:
            continue
        members = np.flatnonzero(labels == label)
        position = np.full(n, -1)
        position[members] = np.arange(len(members))
        ground = position[terminal_node[inside[0]]]
        keep_rows = np.delete(np.arange(len(members)), ground)
        sub = adjacency[members][:, members]
        reduced = (diags(degree[members]) - sub).tocsr()[keep_rows][:, keep_rows]
        solve = splu(csc_matrix(reduced))
        others = inside[1:]
        rows = np.searchsorted(keep_rows, position[terminal_node[others]])
        rhs = np.zeros((len(keep_rows), len(others)))
        rhs[rows, np.arange(len(others))] = 1.0
        z = solve.solve(rhs)[rows]  # Z between the non-ground terminals; ground row is 0
        for i, a in enumerate(others):
            resistance[inside[0], a] = resistance[a, inside[0]] = z[i, i]
            for j in range(i + 1, len(others)):
                b = others[j]
                resistance[a, b] = resistance[b, a] = z[i, i] + z[j, j] - 2 * z[i, j]
    return resistance

