"""Searches on the *known* graph, as compiled kernels over flat cell arrays.

- :mod:`~bamax.search.bfs`: the nearest unexplored cell (the backtrack planner), BFS distances,
  frontier cells;
- :mod:`~bamax.search.astar`: shortest known path to one given cell (A*, hex-distance heuristic);
- :mod:`~bamax.search.frontier`: the frontier cells kept step by step inside compiled episodes;
- :mod:`~bamax.search.minpos`: each agent's MinPos target (fewest agents closer);
- :mod:`~bamax.search.candidates`: nearest frontier cells per agent as assignment columns;
- :mod:`~bamax.search.hungarian`: the pruned candidate searches and matching of ``hungarian``;
- :mod:`~bamax.search.lsap`: SciPy's assignment solver, compiled into preallocated arrays.

Only the known state is read; ties follow direction order (or a seeded order), so every
answer is deterministic.
"""
