"""The browser lab (``l1lab serve``): the only package that imports viser.

Modules, one concept each:

- ``server``: :class:`~lab.app.server.LabApp`, browsers come and go, the display thread,
  presenter mode; :func:`~lab.app.server.serve`.
- ``session`` (no viser): one browser's flight, ghosts, settings and live changes.
- ``view``: one browser's scene and panels, bound to a session.
- ``scene``, ``overlays``: the drawn vehicle; CG, inertia ellipsoid, payloads, thrust
  arrows, trails, ghosts.
- ``controls`` (Fly, Vehicle tabs), ``tuning`` (L1 tab), ``lessons`` (Lesson tab),
  ``panels`` (live plots), ``analysis_panel`` (Analysis tab).
- ``vehicle``, ``references``, ``history``, ``lesson_flights`` (no viser): mass-property
  edits and payload presets, reference presets, the plot buffer, lessons flown live.
"""
