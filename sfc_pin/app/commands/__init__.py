"""The ``sfc-pin`` subcommands, one module each: ``add_parser(subparsers)`` declares it,
``run(args) -> int`` runs it, and ``NEEDS`` names the modules ``run`` imports, optional ones
included, imported before it runs (:mod:`sfc_pin.app.needs`)."""

from sfc_pin.app.commands import (
    bench,
    campaign,
    check,
    crosscheck,
    identify,
    reproduce,
    robots,
    track,
)

__all__ = ["COMMANDS", "bench", "campaign", "check", "crosscheck", "identify", "reproduce",
           "robots", "track"]

#: The subcommand modules, in the order ``sfc-pin --help`` lists them.
COMMANDS = (check, reproduce, track, crosscheck, identify, campaign, bench, robots)
