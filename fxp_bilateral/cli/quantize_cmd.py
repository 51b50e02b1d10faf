"""``fxp-bilateral quantize``: the exact quantization calculator ."""

from __future__ import annotations

import json

import click

from .. import api


class _ValueCommand(click.Command):
    """VALUE may be negative, and may follow ``--`` with the options after it
    (``quantize -- -0.5 --type T``): the ``--`` only says that VALUE is not an option."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if "--" in args:
            args = [a for i, a in enumerate(args) if not (a == "--" and i == args.index("--"))]
        return super().parse_args(ctx, args)


@click.command(cls=_ValueCommand, context_settings={"ignore_unknown_options": True},
               short_help="Quantize one exact decimal value to a fixed-point type.")
@click.argument("value", type=str)
@click.option("--type", "type_str", required=True,
              help="Fixed-point type: <±16,4>, <+-16,4>, <s,16,4>, fixed<16,4>, fxp-s16/12 ...")
@click.option("--round", "rnd", type=click.Choice(["truncate", "half-up", "half-even"]),
              default="half-even", show_default=True)
@click.option("--overflow", "ovf", type=click.Choice(["saturate", "wrap"]), default="saturate",
              show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
def quantize(value: str, type_str: str, rnd: str, ovf: str, as_json: bool) -> None:
    """Quantize the decimal VALUE exactly (never through float) to a type.

    VALUE may be negative, with or without '--': fxp-bilateral quantize -0.5 --type
    '<±8,2>', or fxp-bilateral quantize -- -0.5 --type '<±8,2>'.
    """
    res = api.quantize(value, type_str, rnd, ovf)
    if as_json:
        click.echo(json.dumps(res.to_json(), indent=2))
    else:
        click.echo(res.to_text())
