"""`scarab params`: render a boat's parameter file from the fleet template, compare
a file with an autopilot, push it, save the autopilot's set, set up its MAVLink 2
signing key.

Exit codes follow diff(1): 0 nothing differs (or everything was applied), 1 something
differs (or was not applied), 2 trouble (bad arguments, file or link).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .param_diff import describe, differences, sysid_mismatch
from .param_values import stored_value
from .parm_file import ParmFileError, format_parm, parse_parm_text, read_parm_file
from .render import RenderError, RenderRequest, render_parm, render_px4
from .rover_params import FIRMWARE_PARAMS_DIR, ROVER_4_5, load_rover_params, problem_with

TEMPLATE = FIRMWARE_PARAMS_DIR / "bay-field.template.parm"
PX4_TEMPLATE = FIRMWARE_PARAMS_DIR / "bay-field.px4.template"
NAV_OVERLAYS = {"gps-free": None, "extnav": "bay-field.extnav.parm", "gps": "bay-field.gps.parm"}
FIRMWARES = ("rover-4.5", "rover-4.7", "px4")

_EPILOG = """\
examples:
  scarab params render --boat-id 3 --out boat3.parm         boat 3's file, GPS-free
  scarab params render --boat-id 3 --nav extnav --firmware rover-4.7 --out boat3.parm
  scarab params diff boat3.parm --connect udpout:192.168.3.3:14550
  scarab params push boat3.parm --connect /dev/ttyACM0,115200 --backup before.parm
  scarab params save now.parm --connect tcp:127.0.0.1:5760
  scarab params signing --key boat3.key --generate --connect udpout:192.168.3.3:14550
exit status: 0 nothing differs / all applied, 1 something differs / not applied, 2 trouble
"""


def register(subparsers) -> None:
    """Add `params` with its actions to the `scarab` command's subparsers."""
    params = subparsers.add_parser(
        "params", help="autopilot parameter files: render, diff, push, save",
        description="Field parameter files for the boats' ArduPilot Rover autopilots: write a "
        "boat's file from the fleet template, compare a file with an autopilot, push it, save "
        "the autopilot's set.", epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    params.set_defaults(command_prog=params.prog, command_handler=_no_action(params))
    sub = params.add_subparsers(dest="params_command", metavar="ACTION")

    render = sub.add_parser("render", help="write one boat's parameter file from the fleet template",
                            description="Fills the boat id into the fleet template "
                            f"({TEMPLATE.name}), puts the navigation variant's lines in place, and "
                            "writes ArduPilot 4.5/4.6 or 4.7 names (or the PX4 airframe file).")
    render.add_argument("--boat-id", type=int, required=True, help="boat id = MAVLink system id (1..255)")
    render.add_argument("--nav", choices=list(NAV_OVERLAYS), default="gps-free",
                        help="navigation: gps-free (compass heading, no position; default), extnav "
                        "(companion sends VISION_POSITION_ESTIMATE/ODOMETRY), gps")
    render.add_argument("--firmware", choices=FIRMWARES, default="rover-4.5",
                        help="rover-4.5 (ArduRover 4.5/4.6 names, default), rover-4.7, px4 (airframe file)")
    render.add_argument("--template", default=None, help="template file (default: the fleet template)")
    render.add_argument("--out", default=None, help="file to write (default: standard output)")
    render.set_defaults(command_prog=render.prog, command_handler=_render)

    for name, helptext in (("diff", "list what differs between a .parm file and an autopilot"),
                           ("push", "set the file's values on an autopilot and read each back")):
        p = sub.add_parser(name, help=helptext, description=helptext[0].upper() + helptext[1:] + ". "
                           "Reads all the autopilot's parameters first (missing ones asked for again).")
        p.add_argument("file", help=".parm file (NAME VALUE per line)")
        _link_arguments(p)
        p.set_defaults(command_prog=p.prog, command_handler=_diff if name == "diff" else _push)
    sub.choices["diff"].add_argument("--save", default=None, metavar="FILE",
                                     help="also write the autopilot's whole set to FILE")
    sub.choices["push"].add_argument("--backup", default=None, metavar="FILE",
                                     help="write the autopilot's whole set to FILE before changing anything")
    sub.choices["push"].add_argument("--allow-sysid-change", action="store_true",
                                     help="push a file whose SYSID_THISMAV is not the autopilot's system id")
    save = sub.add_parser("save", help="write an autopilot's whole parameter set to a .parm file",
                          description="Reads every parameter of the autopilot and writes NAME,VALUE lines.")
    save.add_argument("file", help=".parm file to write")
    _link_arguments(save)
    save.set_defaults(command_prog=save.prog, command_handler=_save)
    signing = sub.add_parser("signing", help="set an autopilot's MAVLink 2 signing key (SETUP_SIGNING)",
                             description="Sends the key in SETUP_SIGNING and waits for the autopilot's "
                             "heartbeat signed with it. The same file is then the boat's "
                             "autopilot.signing_key. --clear turns signing off again.")
    signing.add_argument("--key", required=True, metavar="FILE",
                         help="key file: 32 bytes, raw or 64 hex digits, mode 600")
    signing.add_argument("--generate", action="store_true", help="write a new random key to FILE first")
    signing.add_argument("--clear", action="store_true", help="turn the autopilot's signing off (asked signed "
                         "with FILE's key)")
    _link_arguments(signing)
    signing.set_defaults(command_prog=signing.prog, command_handler=_signing)


def _no_action(parser: argparse.ArgumentParser):
    def handler(args: argparse.Namespace) -> int:
        parser.print_help()
        return 2
    return handler


def _link_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", required=True, metavar="URL",
                   help="autopilot link: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, or a serial "
                   "device /dev/ttyACM0[,BAUD] / COM3[,BAUD]")
    p.add_argument("--source-system", type=int, default=255,
                   help="this tool's MAVLink system id, as a GCS (default 255)")
    p.add_argument("--target-system", type=int, default=None,
                   help="the autopilot's system id (default: the first autopilot heard)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the autopilot (default 10)")


def _fail(message: str) -> int:
    print(f"scarab params: {message}", file=sys.stderr)
    return 2


# ---------------------------------------------------------------------------- render
def render_to_text(boat_id: int, nav: str = "gps-free", firmware: str = "rover-4.5",
                   template: Path | None = None) -> str:
    if firmware == "px4":
        path = template or PX4_TEMPLATE
        return render_px4(boat_id, _read_text(path), path.name)
    path = template or TEMPLATE
    overlay = NAV_OVERLAYS[nav]
    overlay_path = path.with_name(overlay) if overlay else None
    return render_parm(RenderRequest(boat_id, path.name, nav, firmware), _read_text(path),
                       _read_text(overlay_path) if overlay_path else None,
                       overlay_path.name if overlay_path else None)


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RenderError(f"{path}: cannot read ({exc.strerror})") from None


def _render(args: argparse.Namespace) -> int:
    try:
        text = render_to_text(args.boat_id, args.nav, args.firmware,
                              Path(args.template) if args.template else None)
    except RenderError as exc:
        return _fail(str(exc))
    if args.firmware == "rover-4.5" and ROVER_4_5.exists():
        defs = load_rover_params(ROVER_4_5)
        problems = [p for line in parse_parm_text(text, "rendered")
                    if (p := problem_with(defs, line.name, line.value))]
        if problems:
            return _fail(f"rendered file is not valid Rover 4.5: {problems[0]}")
    if args.out is None:
        sys.stdout.write(text)
        return 0
    try:
        Path(args.out).write_text(text, encoding="utf-8")
    except OSError as exc:
        return _fail(f"cannot write {args.out} ({exc.strerror})")
    print(f"wrote {args.out}: boat {args.boat_id}, {args.firmware}"
          + ("" if args.firmware == "px4" else f", navigation {args.nav}"))
    return 0


# ---------------------------------------------------------------------------- link actions
def _open(args: argparse.Namespace):
    from .param_link import ParamLink
    link = ParamLink(args.connect, source_system=args.source_system, target_system=args.target_system)
    sysid = link.wait_autopilot(args.timeout)
    print(f"autopilot: system {sysid} on {args.connect}", file=sys.stderr)
    return link


def _save_all(remote, path: str, link) -> None:
    header = [f"parameters of system {link.target_system}, saved by `scarab params` from {link.connect}"]
    Path(path).write_text(format_parm({n: p.value for n, p in remote.items()}, header), encoding="utf-8")
    print(f"saved {len(remote)} parameters to {path}", file=sys.stderr)


def _with_link(args: argparse.Namespace, action) -> int:
    from .param_link import LinkError
    link = None
    try:
        wanted = read_parm_file(args.file) if args.params_command in ("diff", "push") else []
        link = _open(args)
        return action(link, wanted)
    except (ParmFileError, LinkError) as exc:
        return _fail(str(exc))
    except OSError as exc:
        return _fail(f"{exc.filename or 'file'}: {exc.strerror}")
    except KeyboardInterrupt:
        print("scarab params: interrupted", file=sys.stderr)
        return 130
    finally:
        if link is not None:
            link.close()


def _signing(args: argparse.Namespace) -> int:
    import os
    from onboard.link.signing import SigningKeyError, read_key_file, write_key_file
    from .signing_setup import clear_signing, setup_signing
    try:
        if args.generate:
            write_key_file(args.key, os.urandom(32))
            print(f"wrote a new key to {args.key} (mode 600)", file=sys.stderr)
        key = read_key_file(args.key)
    except FileExistsError:
        return _fail(f"--generate: {args.key} exists already; not overwriting a key")
    except (SigningKeyError, OSError) as exc:
        return _fail(str(exc))

    def action(link, _wanted) -> int:
        if args.clear:
            clear_signing(link, key, args.timeout)
            print(f"system {link.target_system} no longer signs", file=sys.stderr)
        else:
            setup_signing(link, key, args.timeout)
            print(f"system {link.target_system} now signs with {args.key}; give the boat "
                  f"autopilot.signing_key: {args.key}", file=sys.stderr)
        return 0
    return _with_link(args, action)


def _diff(args: argparse.Namespace) -> int:
    def action(link, wanted) -> int:
        remote = link.fetch_all()
        if args.save:
            _save_all(remote, args.save, link)
        diffs = differences(wanted, {n: (p.value, p.param_type) for n, p in remote.items()})
        print("\n".join(describe(diffs)))
        return 1 if diffs else 0
    return _with_link(args, action)


def _save(args: argparse.Namespace) -> int:
    def action(link, _wanted) -> int:
        _save_all(link.fetch_all(), args.file, link)
        return 0
    return _with_link(args, action)


def _push(args: argparse.Namespace) -> int:
    def action(link, wanted) -> int:
        remote = link.fetch_all()
        if args.backup:
            _save_all(remote, args.backup, link)
        if not args.allow_sysid_change:
            mismatch = sysid_mismatch(wanted, link.target_system)
            if mismatch:
                return _fail(mismatch)
        diffs = differences(wanted, {n: (p.value, p.param_type) for n, p in remote.items()})
        failed = 0
        applied: list[str] = []
        for d in diffs:
            if d.unknown:
                print(f"{d.name}: the autopilot has no such parameter (not sent)")
                failed += 1
                continue
            back = link.set(d.name, d.file_value, d.param_type)
            if back is None:
                print(f"{d.name}: no answer from the autopilot")
                failed += 1
            elif back.value != stored_value(back.param_type, d.file_value):
                print(f"{d.name}: autopilot kept {back.value:g}, not {d.file_value:g}")
                failed += 1
            else:
                print(f"{d.name}: {d.autopilot_value:g} -> {back.value:g}")
                applied.append(d.name)
        print(f"{len(applied)} set and read back, {failed} not applied, "
              f"{len(wanted) - len(diffs)} already as in the file")
        _reboot_note(applied)
        return 1 if failed else 0
    return _with_link(args, action)


def _reboot_note(applied: list[str]) -> None:
    if not applied or not ROVER_4_5.exists():
        return
    defs = load_rover_params(ROVER_4_5)
    reboot = [n for n in applied if n in defs and defs[n].reboot]
    if reboot:
        print(f"reboot the autopilot for these to take effect: {', '.join(reboot)}")
