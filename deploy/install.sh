#!/usr/bin/env bash
# Installs the four vservo processes as systemd services on the robot PC.
#
#   cargo build --release --workspace --bins
#   sudo deploy/install.sh [--config FILE] [--desired PNG] [--calibration YML] [--root DIR] [--no-systemctl] [--start]
#
# - binaries to /usr/local/bin, units to /etc/systemd/system, the deployment file to
#   /etc/vservo/robot.toml (an existing one is kept), the desired image to
#   /etc/vservo/desired.png (rendered from the deployment file when --desired is not
#   given: right for the simulated camera; a real robot takes a photo at the goal),
#   a real camera's OpenCV calibration to /etc/vservo/camera.yml (what
#   configs/robot.toml names in [scene] calibration_file);
# - /etc/vservo/session.env: a random session token that the control and drive units
#   read, so the drive obeys only the vs-control that systemd starts (an existing one
#   is kept; docs/SAFETY.md);
# - a system user `vservo` that runs the services;
# - `systemctl daemon-reload` and `enable vservo.target` (`--start` also starts it)
#   with the units of the processes this host runs (`[supervisor] processes`, as
#   `vservo host-processes` prints them): all four by default; on a host of a pipeline
#   split across two, its half and vservo-link.service (docs/TWO_HOSTS.md). The
#   installed vservo.target wants exactly those.
# --root DIR installs under DIR (and skips the user and systemctl): a dry run to inspect.
set -euo pipefail
cd "$(dirname "$0")/.."
config=configs/sim.toml
desired=""
calibration=""
root=""
systemctl=1
start=0
while (($#)); do
  case "$1" in
    --config) config="$2"; shift 2 ;;
    --desired) desired="$2"; shift 2 ;;
    --calibration) calibration="$2"; shift 2 ;;
    --root) root="$2"; systemctl=0; shift 2 ;;
    --no-systemctl) systemctl=0; shift ;;
    --start) start=1; shift ;;
    *) echo "install: unknown option $1" >&2; exit 2 ;;
  esac
done
bins=(vs-camera vs-vision vs-control vs-drive vs-link vservo)
# Where cargo put them: CARGO_TARGET_DIR if set, as cargo itself does.
release="${CARGO_TARGET_DIR:-target}/release"
for b in "${bins[@]}"; do
  [ -x "$release/$b" ] || { echo "install: $release/$b missing; run cargo build --release --workspace --bins" >&2; exit 1; }
done
# The deployment file must be valid before anything is installed (rendering checks it).
tmp=$(mktemp --suffix=.png)
trap 'rm -f "$tmp"' EXIT
"$release/vservo" render-desired --config "$config" --out "$tmp"
# The units of this host's processes, in start order.
units=$("$release/vservo" host-processes --config "$config" | sed 's/.*/vservo-&.service/' | tr '\n' ' ')
units=${units% }
[ -z "$desired" ] || [ -f "$desired" ] || { echo "install: $desired not found" >&2; exit 1; }
[ -z "$calibration" ] || [ -f "$calibration" ] || { echo "install: $calibration not found" >&2; exit 1; }
install -d "$root/usr/local/bin" "$root/etc/vservo" "$root/etc/systemd/system" "$root/usr/local/share/doc/vservo"
for b in "${bins[@]}"; do install -m 0755 "$release/$b" "$root/usr/local/bin/$b"; done
if [ -e "$root/etc/vservo/robot.toml" ]; then
  echo "install: keeping the existing $root/etc/vservo/robot.toml" >&2
else
  install -m 0644 "$config" "$root/etc/vservo/robot.toml"
  # A file that extends another (`extends = "sim.toml"`) needs it beside it.
  base=$(sed -n 's/^extends *= *"\(.*\)".*/\1/p' "$config")
  [ -z "$base" ] || install -m 0644 "$(dirname "$config")/$base" "$root/etc/vservo/$base"
fi
if [ -n "$desired" ]; then
  install -m 0644 "$desired" "$root/etc/vservo/desired.png"
else
  "$release/vservo" render-desired --config "$root/etc/vservo/robot.toml" --out "$root/etc/vservo/desired.png"
fi
[ -z "$calibration" ] || install -m 0644 "$calibration" "$root/etc/vservo/camera.yml"
if [ ! -e "$root/etc/vservo/session.env" ]; then
  token=$(od -An -N8 -tx8 /dev/urandom | tr -d ' \n')
  (umask 077; printf 'VSERVO_SESSION_TOKEN=%s\n' "$token" > "$root/etc/vservo/session.env")
fi
install -m 0644 deploy/systemd/*.service deploy/systemd/vservo.target "$root/etc/systemd/system/"
sed -i "s/^Wants=.*/Wants=$units/" "$root/etc/systemd/system/vservo.target"
# Control and the drive are pinned to this machine's last CPU (docs/REALTIME.md).
last_cpu=$(( $(nproc) - 1 ))
sed -i "s/^CPUAffinity=.*/CPUAffinity=$last_cpu/" "$root/etc/systemd/system/vservo-control.service" "$root/etc/systemd/system/vservo-drive.service"
install -m 0644 ARCHITECTURE.md README.md docs/*.md "$root/usr/local/share/doc/vservo/"
if [ -z "$root" ] && ! id vservo >/dev/null 2>&1; then
  useradd --system --no-create-home --shell /usr/sbin/nologin vservo
fi
# systemd reads the environment file as root; only root and the service user read it.
[ -n "$root" ] || { chown root:vservo /etc/vservo/session.env; chmod 0640 /etc/vservo/session.env; }
if ((systemctl)); then
  systemctl daemon-reload
  # shellcheck disable=SC2086 # one word per unit
  systemctl enable vservo.target $units
  ((start)) && systemctl start vservo.target
fi
echo "install: done${root:+ under $root}; units: $units"
