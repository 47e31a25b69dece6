"""The shop: an order service around the robot (``conebot shop``; the ``shop`` extra).

* :mod:`~conebot.shop.store` — the repository: orders, events, cycle times in SQLite (WAL);
* :mod:`~conebot.shop.database` — its file: what it must be, the schema in it;
* :mod:`~conebot.shop.people` — the live people feed from a vision system;
* :mod:`~conebot.shop.planner` — plans (the library's, cached) and wait estimates;
* :mod:`~conebot.shop.executor` — the robot: one order at a time, SSM-monitored, on a clock;
* :mod:`~conebot.shop.arm` — the arm under it: its states, control loop, recovery move;
* :mod:`~conebot.shop.service` — the shop without HTTP (intake, views, stats);
* :mod:`~conebot.shop.web` — framework-free HTTP helpers (body-size limit, strict JSON);
* :mod:`~conebot.shop.api` — the FastAPI app: JSON API, live streams, kiosk and operator pages.

Only :mod:`~conebot.shop.api` needs FastAPI; nothing here is imported by ``import conebot``.
"""
