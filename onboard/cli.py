"""`scarab`: the one console script, and the boat's own commands (`boat`,
`formation design`).

Every top-level command is one line of pyproject.toml's entry-point group
`scarab.commands` (`NAME = "module:function"`): the function is handed the
subparsers and adds the parser NAME with `add_command` (or a group of actions
with `add_group`), naming the handler that runs it. The simulator registers its
own commands the same way, so this package never imports it. Handlers import
their modules when they run, so that `scarab --help` and the boat process start
fast on a small computer.
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
from typing import Callable, Iterable

from onboard.distribution import command_entry_points, version_text

# The module a command may find missing -> the extra that installs it.
EXTRA_OF_MODULE = {"matplotlib": "sim", "cvxpy": "design", "clarabel": "design", "zenoh": "rf", "selenium": "test",
                   "dask": "campaign", "distributed": "campaign"}
# where the module's distribution has another name
DISTRIBUTION_OF_MODULE = {"zenoh": "eclipse-zenoh"}

EXAMPLES_HEADING = "examples:\n"

Handler = Callable[[argparse.Namespace], int]


class _HelpFormatter(argparse.HelpFormatter):
    """Wraps descriptions to the terminal; keeps an examples block's columns."""

    def _fill_text(self, text, width, indent):
        if text.startswith(EXAMPLES_HEADING):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


class CommandParser(argparse.ArgumentParser):
    """A parser with usage examples: in its own --help, and collected into
    `scarab --help`. Each example is (command line, what it does)."""

    def __init__(self, *args, examples: Iterable[tuple[str, str]] = (), **kwargs):
        kwargs.setdefault("formatter_class", _HelpFormatter)
        self.examples = tuple(examples)
        self._command_sets: list[argparse.Action] = []
        if self.examples and "epilog" not in kwargs:
            kwargs["epilog"] = examples_text(self.examples)
        super().__init__(*args, **kwargs)

    def add_subparsers(self, **kwargs):
        commands = super().add_subparsers(**kwargs)
        self._command_sets.append(commands)
        return commands

    def descendants(self) -> list["CommandParser"]:
        """Every command parser under this one, depth first, in the order added."""
        found = []
        for commands in self._command_sets:
            for child in dict.fromkeys(commands.choices.values()):
                found.append(child)
                found.extend(child.descendants())
        return found


def examples_text(examples: Iterable[tuple[str, str]]) -> str:
    examples = list(examples)
    width = max(len(line) for line, _ in examples)
    return EXAMPLES_HEADING + "\n".join(f"  {line:<{width}}  {what}" for line, what in examples)


def add_command(subparsers, name: str, run: Handler, *, help: str, description: str | None = None,
                examples: Iterable[tuple[str, str]] = ()) -> CommandParser:
    """The parser of one command; `run(args)` returns the exit code."""
    parser = subparsers.add_parser(name, help=help, description=description or help, examples=examples)
    parser.set_defaults(command_handler=run, command_prog=parser.prog)
    return parser


def add_group(subparsers, name: str, *, help: str, description: str | None = None,
              metavar: str = "ACTION"):
    """A command made of actions (`scarab NAME ACTION`): the subparsers to add
    the actions to with `add_command`. Without an action it prints its help."""
    parser = subparsers.add_parser(name, help=help, description=description or help)

    def show_help(_args: argparse.Namespace) -> int:
        parser.print_help()
        return 2
    parser.set_defaults(command_handler=show_help, command_prog=parser.prog)
    return parser.add_subparsers(metavar=metavar)


class _VersionAction(argparse.Action):
    """`--version`, worked out only when asked (it may run git)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit()


# --------------------------------------------------------------- boat's commands

def add_boat_command(subparsers) -> None:
    boat = add_command(subparsers, "boat", _run_boat, help="run the onboard process of one boat",
                       description="The onboard process: autopilot link, estimation, "
                       "formation/mission, heading and speed control.",
                       examples=[("scarab boat --config boat.yaml", "the onboard process (what systemd runs)")])
    boat.add_argument("--config", required=True, help="boat configuration YAML")
    boat.add_argument("--log", default=None, help="structured log (JSON lines); overrides log.path")


def _run_boat(args: argparse.Namespace) -> int:
    from onboard.app import main as boat_main
    return boat_main(args.config, args.log)


def add_formation_commands(subparsers) -> None:
    actions = add_group(subparsers, "formation", help="formation tools")
    design = add_command(actions, "design", _run_formation_design,
                         help="design the gains of a shape and sensing graph",
                         description="Designs the formation gains of a shape and its sensing graph "
                         "(a semidefinite programme; needs the [design] extra) and writes the file "
                         "boats load.",
                         examples=[("scarab formation design raft-2x3",
                                    "gains for a shape, written to a file boats load")])
    design.add_argument("shape", help="shape name (e.g. raft-2x3) or path to a shape YAML")
    design.add_argument("--out", default=None, help="gains file to write (default: SHAPE.gains.json)")


def _run_formation_design(args: argparse.Namespace) -> int:
    require_extra("design")
    from onboard.formation.design_command import design_command
    return design_command(args.shape, args.out)


# ------------------------------------------------------------------ the script

def build_parser() -> CommandParser:
    parser = CommandParser(
        prog="scarab",
        description="SCARAB: onboard autonomy and software-in-the-loop simulation for boat swarms.")
    parser.add_argument("--version", action=_VersionAction,
                        help="the version (and, in a checkout, its git commit)")
    subparsers = parser.add_subparsers(metavar="COMMAND")
    for entry in command_entry_points():
        try:
            entry.load()(subparsers)
        except Exception as exc:  # a broken registration must not take the other commands down
            print(f"scarab: command {entry.name!r} ({entry.value}) is unavailable: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)
    examples = [example for command in parser.descendants() for example in command.examples]
    if examples:
        parser.epilog = examples_text(examples)
    return parser


def require_extra(extra: str) -> None:
    """Raise ModuleNotFoundError, which `main` turns into one line naming the
    extra, when a module of `extra` is not installed. Imports nothing."""
    for module, its_extra in EXTRA_OF_MODULE.items():
        if its_extra == extra and importlib.util.find_spec(module) is None:
            raise ModuleNotFoundError(f"No module named {module!r}", name=module)


def missing_extra_message(command: str, exc: ModuleNotFoundError) -> str | None:
    """The one line for a module an extra would have installed; None otherwise."""
    extra = EXTRA_OF_MODULE.get((exc.name or "").split(".")[0])
    if extra is None:
        return None
    return f"{command}: needs the [{extra}] extra: pip install 'scarab[{extra}]'"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    run: Handler | None = getattr(args, "command_handler", None)
    if run is None:
        parser.print_help()
        return 2
    try:
        return run(args)
    except KeyboardInterrupt:
        print("scarab: interrupted", file=sys.stderr)
        return 130
    except ModuleNotFoundError as exc:
        message = missing_extra_message(args.command_prog, exc)
        if message is None:
            raise
        print(message, file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
