"""Pictures (optional extra ``conebot[viz]``): still views, animations, profiles, maps, HTML.

Nothing below this package imports matplotlib. Still pictures draw into the caller's axes (or
a pyplot-free figure) and return the figure; the library never selects a backend.

* :mod:`~conebot.viz.scene` — the arm and the cell in a 3-D axes;
* :mod:`~conebot.viz.render` — ``plot_arm``, ``plot_profiles``, ``plot_tcp``,
  ``plot_workspace`` and ``save_figure``;
* :mod:`~conebot.viz.animate` — the order cycle as GIF or MP4;
* :mod:`~conebot.viz.html` — a self-contained interactive viewer (plotly).
"""
