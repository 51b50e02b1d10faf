"""``fxp-bilateral verify``: build the generated code and run it on the golden vectors."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..targets.verify import verify as run_verify
from ..targets.writer import expand_targets
from .options import config_option, get_pipeline


@click.command()
@click.argument("target")
@click.option("--vectors", "vectors_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("vectors"), show_default=True, help="Golden vector folder.")
@config_option
@click.option("--code", "code_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Verify this generated folder (with c/, hls/) instead of "
                                 "generating the code afresh.")
@click.option("--ap-types", "ap_types", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Folder of Xilinx's ap_fixed.h (default: an installed hls4ml).")
@click.option("--sanitize", is_flag=True,
              help="Also run the C on the stress set under -fsanitize=undefined,address.")
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
def verify(target: str, vectors_dir: Path, config_path: Path | None, code_dir: Path | None,
           ap_types: Path | None, sanitize: bool, as_json: bool) -> None:
    """Prove the generated TARGET (c, hls or all) bit-exact on every vector set."""
    pipe = get_pipeline(config_path)
    if not vectors_dir.is_dir():
        raise click.UsageError(f"{vectors_dir}: vector folder not found; run "
                               "'fxp-bilateral vectors' or pass --vectors DIR")
    res = run_verify(pipe, expand_targets(target), vectors_dir, code_dir, ap_types, sanitize)
    ok = all(r.passed for r in res)
    if as_json:
        click.echo(json.dumps({"passed": ok, "results": [r.to_json() for r in res]}, indent=2))
    else:
        for r in res:
            status = "pass" if r.passed else "FAIL"
            click.echo(f"{status}  {r.target:11s} {r.vector_set:8s} {r.steps:7d} steps  "
                       f"{'' if r.passed else r.message}".rstrip())
        n = sum(r.steps for r in res)
        click.echo(f"{'all passed' if ok else 'MISMATCH'}: {len(res)} runs, {n} steps checked")
    if not ok:
        raise SystemExit(1)


def register(cli: click.Group) -> None:
    cli.add_command(verify)
