"""``conebot shop``: the order service (kiosk, operator, queue, executor) on uvicorn."""

from __future__ import annotations

import argparse
import os
import secrets
import sys
from pathlib import Path
from typing import Any

from conebot.cli.args import EXIT_OK, UsageError, add_cell, add_law, bounded, cell_from, flag
from conebot.cli.output import say

TOKEN_ENV = "CONEBOT_SHOP_TOKEN"
MAX_TOKEN_BYTES = 4096


def _token(args: argparse.Namespace) -> tuple[str, str]:
    """The operator token and where it came from: --token-file, the environment, or new."""
    if args.token_file is not None:
        path = Path(args.token_file)
        try:
            raw = path.read_bytes()[: MAX_TOKEN_BYTES + 1]
        except OSError as exc:
            raise UsageError(f"--token-file {path}: cannot read ({exc.strerror})") from None
        token = raw.decode("utf-8", "replace").strip()
        if not token or len(raw) > MAX_TOKEN_BYTES:
            raise UsageError(
                f"--token-file {path}: needs one token of 1 to "
                f"{MAX_TOKEN_BYTES} bytes, got {len(raw)} bytes"
            )
        return token, f"from {path}"
    env = os.environ.get(TOKEN_ENV, "").strip()
    if env:
        return env, f"from ${TOKEN_ENV}"
    return secrets.token_urlsafe(18), "new"


def cmd_shop(args: argparse.Namespace) -> int:
    """Run the shop until interrupted."""
    try:
        import uvicorn

        from conebot.shop.api import create_app
        from conebot.shop.service import Shop
    except ImportError as exc:
        raise UsageError(
            f"conebot shop needs the shop extra: pip install 'conebot[shop]' "
            f"({exc.name} is missing)"
        ) from None
    cell = cell_from(args)
    token, source = _token(args)
    db = Path(args.db)
    if not db.parent.is_dir():
        raise UsageError(f"--db {db}: folder {db.parent} does not exist")
    from conebot.shop.database import check_database

    with flag("--db"):  # before SQLite opens it: a file that is something else stays as it was
        check_database(db)
    if args.driver == "dynamixel" and not args.serial_port:
        raise UsageError("--driver dynamixel needs --serial-port DEV (e.g. /dev/ttyUSB0)")
    if args.driver != "dynamixel" and args.serial_port:
        raise UsageError(f"--serial-port {args.serial_port}: only the dynamixel driver has one")
    if args.driver == "dynamixel" and args.speed != 1.0:
        raise UsageError(f"--speed {args.speed:g}: real motors run at --speed 1 only")
    shop = Shop(
        cell,
        db,
        speed=args.speed,
        law=args.law,
        require_people=args.require_people,
        driver=args.driver,
        port=args.serial_port,
        baud=args.baud,
        keep_recordings=args.keep_recordings,
    )
    try:
        shop.start_driver()
    except BaseException:
        shop.close()
        raise
    app = create_app(shop, token)
    base = f"http://{args.host}:{args.port}"
    say(
        f"conebot shop: cell {cell.name}, database {db}, speed {args.speed:g}×, "
        f"driver {args.driver}\n"
        f"  kiosk     {base}/\n  operator  {base}/operator\n  API docs  {base}/docs",
        sys.stderr,
    )
    say(
        f"  operator token ({source}): {token}"
        if source == "new"
        else f"  operator token {source}",
        sys.stderr,
    )
    uvicorn.run(app, host=args.host, port=args.port, log_level=args.log_level, access_log=False)
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``shop`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "shop",
        help="run the shop: kiosk and operator pages, a crash-safe queue, the robot executor",
        description=(
            "Serve orders from a kiosk page and a JSON API (OpenAPI at /docs), one at a time in "
            "queue order, each planned and verified, streamed to the arm's driver and read back "
            "every control cycle, with live speed-and-separation monitoring of the people a "
            "vision system posts to /api/people. One shop per database and per arm: a second "
            "on the same --db or --serial-port is refused (exit 2). "
            "Orders live in an SQLite file and survive a crash; the one being prepared is "
            "marked interrupted. Every order's run is recorded (MCAP, see conebot replay; "
            "GET /api/orders/ID/recording). Operator endpoints need the bearer token "
            f"(--token-file, or ${TOKEN_ENV}; otherwise a new one is printed). Needs the shop "
            "extra."
        ),
        epilog=(
            "examples:\n  conebot shop\n"
            "  conebot shop --cell compact --speed 10 --port 8080\n"
            "  conebot shop --cell compact --driver mujoco --speed 5\n"
            "  conebot shop --cell compact --driver dynamixel --serial-port /dev/ttyUSB0\n"
            "  CONEBOT_SHOP_TOKEN=s3cret conebot shop --db /var/lib/conebot/shop.sqlite\n"
            "  curl -X POST localhost:8000/api/orders -H 'Content-Type: application/json' \\\n"
            '       -H \'Idempotency-Key: k1\' -d \'{"flavors": ["vanilla", "mango"]}\''
        ),
    )
    add_cell(p)
    add_law(p)
    p.add_argument(
        "--db",
        default="shop.sqlite",
        metavar="FILE",
        help="SQLite database (created if missing; default shop.sqlite)",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1)")
    p.add_argument("--port", type=bounded(int, 1, 65535), default=8000, help="port (8000)")
    p.add_argument(
        "--speed",
        type=bounded(float, 0.01, 1000.0),
        default=1.0,
        help="cycle seconds per wall second, for demos (1.0 = real time)",
    )
    p.add_argument("--token-file", metavar="FILE", help="file holding the operator token")
    p.add_argument(
        "--require-people",
        action="store_true",
        help="the arm moves only while fresh people data arrives (a vision system)",
    )
    p.add_argument(
        "--driver",
        choices=["ideal", "mujoco", "dynamixel"],
        default="ideal",
        help="the arm: ideal (position = command; default), mujoco (the physics "
        "twin in closed loop) or dynamixel (real servos on --serial-port)",
    )
    p.add_argument(
        "--serial-port",
        metavar="DEV",
        help="the Dynamixel bus's serial port (--port is the HTTP port)",
    )
    p.add_argument(
        "--baud",
        type=bounded(int, 9600, 4_500_000),
        default=None,
        help="bus speed [bit/s] (default: the cell's [driver] baud)",
    )
    p.add_argument(
        "--keep-recordings",
        type=bounded(int, 0, 1_000_000),
        default=100,
        metavar="N",
        help="flight recordings kept, one MCAP file per order in DB-STEM-recordings/ "
        "beside --db, the oldest deleted beyond N; 0: none (default 100)",
    )
    p.add_argument(
        "--log-level",
        default="warning",
        choices=["critical", "error", "warning", "info", "debug"],
        help="uvicorn's log level (warning)",
    )
    p.set_defaults(func=cmd_shop)
