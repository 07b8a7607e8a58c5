"""The ``sfc-pin`` subcommands, a module each: ``add_parser(subparsers)`` declares it,
``run(args) -> int`` runs it, ``NEEDS`` names what it imports first (:mod:`sfc_pin.app.needs`)."""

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
