"""Pictures of mazes and episodes: PNG, GIF, a live window, and the offline HTML viewer.

- :mod:`~bamax.viz.render`: pure-numpy hex drawing (:class:`MazeCanvas`), PNG/GIF files and the
  ``human`` / ``rgb_array`` render modes of the environments;
- :mod:`~bamax.viz.viewer`: ``bamax view``, one self-contained HTML page per episode file.

It draws what it is given and knows nothing of how mazes are explored.
"""
