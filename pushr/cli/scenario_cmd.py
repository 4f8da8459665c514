"""``pushr scenario``: list, validate, show, export and import scenarios."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pushr.cli.common import add_json_flag, add_scenario_argument, flags_for, print_json


def register(groups: Any) -> None:
    group = groups.add_parser("scenario", help="list, validate, draw, export and import scenarios")
    commands = group.add_subparsers(title="commands", metavar="COMMAND", parser_class=type(group))
    commands.required = True

    p = commands.add_parser("list", help="the built-in scenarios with their robot and block counts")
    add_json_flag(p)
    p.set_defaults(handler=cmd_list)

    p = commands.add_parser("validate", help="load and check a scenario; --json prints it normalized")
    add_scenario_argument(p)
    add_json_flag(p)
    p.set_defaults(handler=cmd_validate)

    p = commands.add_parser("show", help="draw a scenario (cars at their starts, blocks, goals) to a picture")
    add_scenario_argument(p)
    p.add_argument("--png", required=True, metavar="OUT.png", help="picture to write (.png; .pdf and .svg also work)")
    add_json_flag(p)
    p.set_defaults(handler=cmd_show)

    p = commands.add_parser("export", help="write a scenario in the project's own YAML format")
    add_scenario_argument(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT.yaml", help="file to write")
    add_json_flag(p)
    p.set_defaults(handler=cmd_export)

    p = commands.add_parser(
        "generate", help="write a generated instance: a warehouse (shelf rows) or an open square, for scaling studies"
    )
    p.add_argument("kind", choices=("warehouse", "open"), help="warehouse: shelf rows and aisles; open: no obstacles")
    p.add_argument("--robots", type=int, default=16, metavar="N", help="robots (default 16)")
    p.add_argument("--blocks", type=int, default=16, metavar="N", help="blocks (default 16)")
    p.add_argument("--size", type=float, default=16.0, metavar="M", help="side of the square (m, default 16)")
    p.add_argument("--seed", type=int, default=0, help="the generator's seed (default 0)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.yaml", help="file to write")
    add_json_flag(p)
    p.set_defaults(handler=cmd_generate)

    p = commands.add_parser(
        "import", help="convert an upstream PuSHR benchmark file or a CL-CBS instance to the project's format"
    )
    p.add_argument(
        "upstream",
        metavar="UPSTREAM.yaml",
        help="an upstream benchmark file (any of the three layouts), or a CL-CBS instance (with --clcbs-config)",
    )
    p.add_argument(
        "--clcbs-config",
        metavar="CONFIG.yaml",
        help="CL-CBS's car config, for a CL-CBS instance (its car goes into the scenario; docs/navigation.md)",
    )
    p.add_argument("-o", "--output", required=True, metavar="OUT.yaml", help="file to write")
    p.add_argument("--name", help="scenario name to record (default: the upstream file name)")
    add_json_flag(p)
    p.set_defaults(handler=cmd_import)


def _summary(scenario: Any) -> str:
    from pushr.api.scenarios import summary

    return summary(scenario)


def cmd_list(args: argparse.Namespace) -> int:
    from pushr.api import list_scenarios

    rows = [info.to_dict() for info in list_scenarios()]
    if args.json:
        print_json(rows)
    else:
        print(f"{'name':<6} {'robots':>6} {'blocks':>6}  description")
        for r in rows:
            print(f"{r['name']:<6} {r['robots']:>6} {r['blocks']:>6}  {r['description']}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from pushr.api import validate_scenario

    checked = validate_scenario(args.scenario)
    if args.json:
        print_json(checked.to_dict())
    else:
        print(f"valid: {checked.summary}")
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    from pushr.api import draw_scenario, load_scenario

    scenario = load_scenario(args.scenario)
    with flags_for({"path": "--png"}):
        draw_scenario(scenario, args.png)
    if args.json:
        print_json({"scenario": scenario.name, "png": str(Path(args.png))})
    else:
        print(f"wrote {args.png}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from pushr.models.scenario_io import load_scenario

    return _write(load_scenario(args.scenario), args)


def _write(scenario: Any, args: argparse.Namespace) -> int:
    """Write ``scenario`` in the project's format to ``--output`` and say so (``--json``: its name and the file)."""
    from pushr.models.scenario_io import scenario_to_yaml
    from pushr.util.atomic import write_text

    write_text(args.output, scenario_to_yaml(scenario), field="--output")
    if args.json:
        print_json({"scenario": scenario.name, "output": str(Path(args.output))})
    else:
        print(f"wrote {args.output} ({_summary(scenario)})")
    return 0


def cmd_generate(args: argparse.Namespace) -> int:
    """A generated instance (experiments.generated) in the project's format: the warehouse comes with its fixed
    assignment (``pushr run OUT.yaml --assignment fixed``: ECBS-TA does not finish 16 x 16 within 60 s)."""
    from experiments.generated import generated_scenario, warehouse_scenario
    from pushr.util.errors import FieldError

    for flag, value in (("--robots", args.robots), ("--blocks", args.blocks)):
        if value < 1:
            raise FieldError(flag, f"must be >= 1, got {value}")
    if not args.size > 0:
        raise FieldError("--size", f"must be > 0 m, got {args.size:g}")
    if args.kind == "warehouse":
        scenario = warehouse_scenario(args.robots, args.blocks, size=args.size, seed=args.seed)
    else:
        scenario = generated_scenario(args.robots, args.blocks, size=args.size, seed=args.seed)
    return _write(scenario, args)


def cmd_import(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from pushr.models.clcbs_io import load_clcbs_instance, read_clcbs_config, sniff_clcbs_instance
    from pushr.models.scenario_io import import_upstream, scenario_to_yaml
    from pushr.util.atomic import write_text
    from pushr.util.errors import FieldError

    if sniff_clcbs_instance(args.upstream):
        if args.clcbs_config is None:
            raise FieldError("--clcbs-config", f"required: '{args.upstream}' is a CL-CBS instance")
        scenario = load_clcbs_instance(args.upstream, read_clcbs_config(args.clcbs_config), field="UPSTREAM")
        source = {"source": Path(args.upstream).name, **scenario.provenance}
        scenario = replace(scenario, name=args.name or scenario.name, provenance=source)
        text = scenario_to_yaml(scenario)
    elif args.clcbs_config is not None:
        raise FieldError("--clcbs-config", f"'{args.upstream}' is not a CL-CBS instance (it has no 'map' and 'agents')")
    else:
        scenario, text = import_upstream(args.upstream, name=args.name)
    write_text(args.output, text, field="--output")
    if args.json:
        print_json(
            {"scenario": scenario.name, "format": scenario.provenance.get("format"), "output": str(Path(args.output))}
        )
    else:
        print(f"wrote {args.output} ({_summary(scenario)}; from {scenario.provenance.get('format')})")
    return 0
