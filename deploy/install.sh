#!/usr/bin/env bash
# Install the SCARAB boat process on a boat computer (Debian/Ubuntu/Raspberry Pi OS
# with systemd and Python >= 3.11). Run from a checkout of the repository:
#
#   sudo deploy/install.sh --boat-id 3            # install, enable and start
#   sudo deploy/install.sh --boat-id 3 --no-start # install and enable only
#   sudo deploy/install.sh --boat-id 3 --offline  # upgrade without a network (see below)
#   sudo deploy/install.sh --boat-id 3 --rf-allowed   # let the process use the network (RF bus)
#   deploy/install.sh --boat-id 3 --dry-run       # print what would be done
#   deploy/install.sh --boat-id 3 --print-config  # print the boat.yaml it would write
#   deploy/install.sh --boat-id 3 --prefix DIR    # everything under DIR, nothing system-wide
#
# What it does: creates the `scarab` system user (groups dialout and video), a
# virtualenv in /opt/scarab/venv with this checkout installed, /etc/scarab/boat.yaml
# from onboard/defaults/boat.yaml (idle: it arms nothing and moves nothing) and
# /etc/scarab/autopilot.parm (the boat's field parameters, for `scarab preflight`),
# both only if they do not exist yet, /var/lib/scarab/logs, /usr/local/bin/scarab,
# the udev rule /dev/autopilot and the systemd unit scarab-boat.service.
#
# --offline installs with what the virtualenv already holds (no package index): a
# boat on the water re-running this to upgrade its code. The first install needs
# the network (or PIP_FIND_LINKS with wheels of every dependency).
# --prefix DIR puts every file under DIR (DIR/opt/scarab, DIR/etc/scarab, ...), with
# the unit's paths pointing there, and creates no user and touches no service: for
# trying the install, and for its test.
set -euo pipefail

BOAT_ID=""
START=1
DRY_RUN=0
PRINT_CONFIG=0
OFFLINE=0
RF_ALLOWED=0
ROOT=""
PYTHON=${PYTHON:-python3}

usage() { sed -n '2,25p' "$0" | sed 's/^# \{0,1\}//'; }

while [[ $# -gt 0 ]]; do
    case "$1" in
        --boat-id) BOAT_ID="${2:-}"; shift 2 ;;
        --no-start) START=0; shift ;;
        --dry-run) DRY_RUN=1; shift ;;
        --print-config) PRINT_CONFIG=1; shift ;;
        --offline) OFFLINE=1; shift ;;
        --rf-allowed) RF_ALLOWED=1; shift ;;
        --prefix) ROOT="${2:-}"; shift 2
                  if [[ -z "$ROOT" || "$ROOT" != /* ]]; then
                      echo "install.sh: --prefix needs an absolute folder" >&2; exit 2
                  fi
                  ROOT="${ROOT%/}" ;;
        -h|--help) usage; exit 0 ;;
        *) echo "install.sh: unknown option $1 (try --help)" >&2; exit 2 ;;
    esac
done

if [[ ! "$BOAT_ID" =~ ^[0-9]+$ ]] || (( BOAT_ID < 1 || BOAT_ID > 255 )); then
    echo "install.sh: --boat-id N is required (1..255: the boat's MAVLink system id)" >&2
    exit 2
fi

PREFIX=$ROOT/opt/scarab
ETC=$ROOT/etc/scarab
STATE=$ROOT/var/lib/scarab
UNIT_DIR=$ROOT/etc/systemd/system
UDEV_DIR=$ROOT/etc/udev/rules.d
SYSTEM=1                       # a real install: user, service, udev
[[ -n "$ROOT" ]] && SYSTEM=0

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -f "$REPO/pyproject.toml" || ! -f "$REPO/onboard/defaults/boat.yaml" ]]; then
    echo "install.sh: run it from a SCARAB checkout (no pyproject.toml in $REPO)" >&2
    exit 2
fi

run() {
    if (( DRY_RUN )); then
        printf '+ %s\n' "$*"
    else
        "$@"
    fi
}

system() {   # a step that changes the machine itself: skipped (and shown) under --prefix
    if (( SYSTEM )); then
        run "$@"
    else
        printf 'install.sh: (--prefix: not run) %s\n' "$*"
    fi
}

boat_config_for() {   # the installed example, with this boat's id, port and paths
    sed -e "s/^boat_id: 1 /boat_id: $1 /" \
        -e "s/^name: boat1 /name: boat$1 /" \
        -e "s#^  url: udpout:127.0.0.1:14550\$#  url: udpout:127.0.0.1:$2#" \
        -e "s/^  system_id: 1 /  system_id: $1 /" \
        -e "s#^  path: scarab-boat1.jsonl#  path: $STATE/logs/boat$1-{start}.jsonl#" \
        -e "s#^  params_file: autopilot.parm#  params_file: $ETC/autopilot.parm#" \
        "$REPO/onboard/defaults/boat.yaml"
}

unit_for_prefix() {   # the unit with its paths under the prefix
    sed -e "s#/opt/scarab#$PREFIX#g" -e "s#/etc/scarab#$ETC#g" -e "s#/var/lib/scarab#$STATE#g" \
        "$REPO/deploy/scarab-boat.service"
}

if (( PRINT_CONFIG )); then
    boat_config_for "$BOAT_ID" $((14550 + 10 * (BOAT_ID - 1)))
    exit 0
fi

if (( ! DRY_RUN && SYSTEM )) && [[ $EUID -ne 0 ]]; then
    echo "install.sh: needs root (sudo), or use --dry-run to see the steps" >&2
    exit 2
fi

if ! "$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
    echo "install.sh: $PYTHON is missing or older than 3.11 (set PYTHON=/path/to/python3.11)" >&2
    exit 2
fi


# 1. user and folders
if (( SYSTEM )) && ! id scarab >/dev/null 2>&1; then
    run useradd --system --home-dir "$STATE" --shell /usr/sbin/nologin --groups dialout,video scarab
elif (( SYSTEM )); then
    run usermod --append --groups dialout,video scarab
fi
run install -d -m 0755 "$PREFIX" "$ETC" "$UNIT_DIR" "$UDEV_DIR"
if (( SYSTEM )); then
    run install -d -o scarab -g scarab -m 0755 "$STATE" "$STATE/logs"
else
    run install -d -m 0755 "$STATE" "$STATE/logs"
fi

# 2. the code: a copy of this checkout and a virtualenv with it installed
copy_checkout() {   # the source tree without the developer's venv, git history or run outputs
    rm -rf "$PREFIX/src" && mkdir -p "$PREFIX/src"
    tar -C "$REPO" --exclude=./.venv --exclude=./.git --exclude=./runs --exclude='*.egg-info' \
        --exclude=__pycache__ --exclude=./build -cf - . | tar -C "$PREFIX/src" -xf -
}
run copy_checkout
if [[ ! -x "$PREFIX/venv/bin/python" ]]; then
    if (( OFFLINE )); then
        echo "install.sh: --offline needs an existing $PREFIX/venv (the first install needs the network)" >&2
        exit 2
    fi
    run "$PYTHON" -m venv "$PREFIX/venv"
fi
if (( OFFLINE )); then
    PIP_INSTALL=(-m pip install --quiet --no-index --no-build-isolation)
else
    run "$PREFIX/venv/bin/python" -m pip install --quiet --upgrade pip
    # the build tools stay in the venv, so a later --offline upgrade can build the code
    run "$PREFIX/venv/bin/python" -m pip install --quiet "setuptools>=68" wheel
    PIP_INSTALL=(-m pip install --quiet)
fi
run "$PREFIX/venv/bin/python" "${PIP_INSTALL[@]}" "$PREFIX/src"
run install -d -m 0755 "$ROOT/usr/local/bin"
run ln -sfn "$PREFIX/venv/bin/scarab" "$ROOT/usr/local/bin/scarab"     # `scarab preflight`, `scarab log` for the crew

# 3. the configuration and the boat's field parameters (never overwrite the crew's files)
PORT=$((14550 + 10 * (BOAT_ID - 1)))
if [[ -e "$ETC/boat.yaml" ]]; then
    echo "install.sh: keeping existing $ETC/boat.yaml"
elif (( DRY_RUN )); then
    echo "+ write $ETC/boat.yaml (boat_id $BOAT_ID, mission idle, autopilot udpout:127.0.0.1:$PORT)"
else
    boat_config_for "$BOAT_ID" "$PORT" > "$ETC/boat.yaml"
    chmod 0644 "$ETC/boat.yaml"
fi
if [[ -e "$ETC/autopilot.parm" ]]; then
    echo "install.sh: keeping existing $ETC/autopilot.parm"
else
    # run from the copied checkout: `scarab params` reads its firmware_params/
    run env -C "$PREFIX/src" "$PREFIX/venv/bin/python" -m onboard.cli params render --boat-id "$BOAT_ID" \
        --out "$ETC/autopilot.parm"
fi

# 4. check the configuration before enabling anything
if (( ! DRY_RUN )); then
    "$PREFIX/venv/bin/python" - "$ETC/boat.yaml" <<'PY'
import sys
from onboard.config import load_config, ConfigError
try:
    cfg = load_config(sys.argv[1])
except ConfigError as exc:
    print(f'install.sh: {exc}', file=sys.stderr); sys.exit(2)
print(f'install.sh: config ok: boat {cfg.boat_id}, mission {cfg.mission_type}, {cfg.output_mode}, '
      f'autopilot {cfg.autopilot.url}')
PY
fi

# 5. the udev rule and the service
run install -m 0644 "$REPO/deploy/99-scarab-autopilot.rules" "$UDEV_DIR/99-scarab-autopilot.rules"
system udevadm control --reload
system udevadm trigger --subsystem-match=tty
if (( DRY_RUN )); then
    echo "+ write $UNIT_DIR/scarab-boat.service"
else
    unit_for_prefix > "$UNIT_DIR/scarab-boat.service"
    chmod 0644 "$UNIT_DIR/scarab-boat.service"
fi
DROPIN="$UNIT_DIR/scarab-boat.service.d/rf-allowed.conf"
if (( RF_ALLOWED )); then
    run install -d -m 0755 "$(dirname "$DROPIN")"
    if (( DRY_RUN )); then
        echo "+ write $DROPIN (no address filter)"
    else
        printf '# install.sh --rf-allowed: the RF bus may use the network\n[Service]\nIPAddressAllow=\nIPAddressDeny=\n' \
            > "$DROPIN"
    fi
elif [[ -e "$DROPIN" ]]; then
    run rm -f "$DROPIN"
fi
system systemctl daemon-reload
system systemctl enable scarab-boat.service
if (( START )); then
    # --no-block: the unit is Type=notify, and without an autopilot it waits for one
    system systemctl restart --no-block scarab-boat.service
    echo "install.sh: started; follow it with: journalctl -u scarab-boat -f"
else
    echo "install.sh: enabled; start it with: sudo systemctl start scarab-boat"
fi
