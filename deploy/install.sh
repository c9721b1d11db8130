#!/usr/bin/env bash
# Installs the four vservo processes as systemd services on the robot PC.
#
#   cargo build --release --workspace --bins
#   sudo deploy/install.sh [--config FILE] [--replace-config] [--desired PNG] [--calibration YML] [--root DIR] [--no-systemctl] [--start]
#
# - binaries to /usr/local/bin, the deployment file to /etc/vservo/robot.toml, the
#   desired image to /etc/vservo/desired.png (rendered from the deployment file on the
#   first install when --desired is not given: right for the simulated camera; a real
#   robot takes a photo at the goal), a real camera's OpenCV calibration to
#   /etc/vservo/camera.yml (what configs/robot.toml names in [scene] calibration_file);
# - the units of the processes this host runs (`[supervisor] processes`, as `vservo
#   host-processes` prints them): all four by default; on a host of a pipeline split
#   across two, its half and vservo-link.service (docs/TWO_HOSTS.md). vservo.target
#   wants exactly those, and no unit wants another, so starting it starts this host's
#   processes and no others. Where control or the drive runs, vservo-session.service
#   draws a new session token into /run/vservo/session.env each time the pipeline
#   starts (docs/SAFETY.md);
# - a system user `vservo` that runs the services;
# - `systemctl daemon-reload` and `enable vservo.target` and those units (`--start`
#   also starts it).
# Run again (an upgrade), it is safe: without --config it keeps the installed
# deployment file; an existing goal image is never replaced without --desired; a
# --config other than the installed one is refused unless --replace-config is given,
# which replaces the deployment file and disables and removes the units the new file
# no longer runs.
# --root DIR installs under DIR (and skips the user and systemctl): a dry run to inspect.
set -euo pipefail
cd "$(dirname "$0")/.."
config=""
replace_config=0
desired=""
calibration=""
root=""
systemctl=1
start=0
while (($#)); do
  case "$1" in
    --config) config="$2"; shift 2 ;;
    --replace-config) replace_config=1; shift ;;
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
installed="$root/etc/vservo/robot.toml"
if [ -z "$config" ]; then
  if [ -e "$installed" ]; then
    config="$installed"
    echo "install: keeping the installed $installed" >&2
  else
    config=configs/sim.toml
  fi
fi
# The deployment file must be valid before anything is installed (rendering checks it).
tmp=$(mktemp --suffix=.png)
trap 'rm -f "$tmp"' EXIT
"$release/vservo" render-desired --config "$config" --out "$tmp"
base=$(sed -n 's/^extends *= *"\(.*\)".*/\1/p' "$config")
# Another deployment over an installed one only when told: it changes what this host
# runs (and a two-host half's [link]).
replacing=0
if [ -e "$installed" ] && [ "$(realpath "$config")" != "$(realpath "$installed")" ]; then
  same=1
  cmp -s "$config" "$installed" || same=0
  if [ -n "$base" ] && ! cmp -s "$(dirname "$config")/$base" "$root/etc/vservo/$base"; then same=0; fi
  if ((same == 0)); then
    if ((replace_config == 0)); then
      echo "install: $installed is another deployment than $config; refusing to replace it. Give --replace-config to replace it (the units it no longer runs are disabled), or leave out --config to keep it" >&2
      exit 1
    fi
    replacing=1
  fi
fi
# The units of this host's processes, in start order; the session unit where control
# or the drive runs.
processes=$("$release/vservo" host-processes --config "$config")
units=$(echo "$processes" | sed 's/.*/vservo-&.service/' | tr '\n' ' ')
units=${units% }
wanted="$units"
if echo "$processes" | grep -qx -e control -e drive; then wanted="vservo-session.service $units"; fi
[ -z "$desired" ] || [ -f "$desired" ] || { echo "install: $desired not found" >&2; exit 1; }
[ -z "$calibration" ] || [ -f "$calibration" ] || { echo "install: $calibration not found" >&2; exit 1; }
install -d "$root/usr/local/bin" "$root/etc/vservo" "$root/etc/systemd/system" "$root/usr/local/share/doc/vservo"
for b in "${bins[@]}"; do install -m 0755 "$release/$b" "$root/usr/local/bin/$b"; done
if [ "$(realpath "$config")" != "$(realpath -m "$installed")" ]; then
  ((replacing == 0)) || echo "install: replacing $installed with $config" >&2
  install -m 0644 "$config" "$installed"
  # A file that extends another (`extends = "sim.toml"`) needs it beside it.
  [ -z "$base" ] || install -m 0644 "$(dirname "$config")/$base" "$root/etc/vservo/$base"
fi
if [ -n "$desired" ]; then
  install -m 0644 "$desired" "$root/etc/vservo/desired.png"
elif [ -e "$root/etc/vservo/desired.png" ]; then
  echo "install: keeping the existing goal image $root/etc/vservo/desired.png (--desired replaces it)" >&2
else
  install -m 0644 "$tmp" "$root/etc/vservo/desired.png"
fi
[ -z "$calibration" ] || install -m 0644 "$calibration" "$root/etc/vservo/camera.yml"
# The long-lived token of earlier installs: the session unit draws one per run now.
rm -f "$root/etc/vservo/session.env"
# Units of ours that an earlier install enabled and this host no longer runs (only
# ours: a unit of the operator's own named vservo-* is left alone).
for u in vservo-session.service vservo-drive.service vservo-link.service vservo-camera.service vservo-vision.service vservo-control.service; do
  f="$root/etc/systemd/system/$u"
  [ -e "$f" ] || continue
  case " $wanted " in *" $u "*) continue ;; esac
  if ((systemctl)); then systemctl disable --now "$u" || true; fi
  rm -f "$f"
  echo "install: removed $u (not run by this host any more)" >&2
done
for u in $wanted; do install -m 0644 "deploy/systemd/$u" "$root/etc/systemd/system/$u"; done
install -m 0644 deploy/systemd/vservo.target "$root/etc/systemd/system/"
sed -i "s/^Wants=.*/Wants=$wanted/" "$root/etc/systemd/system/vservo.target"
# Control and the drive are pinned to this machine's last CPU (docs/REALTIME.md).
last_cpu=$(( $(nproc) - 1 ))
for u in vservo-control.service vservo-drive.service; do
  f="$root/etc/systemd/system/$u"
  [ ! -e "$f" ] || sed -i "s/^CPUAffinity=.*/CPUAffinity=$last_cpu/" "$f"
done
install -m 0644 ARCHITECTURE.md README.md docs/*.md "$root/usr/local/share/doc/vservo/"
if [ -z "$root" ] && ! id vservo >/dev/null 2>&1; then
  useradd --system --no-create-home --shell /usr/sbin/nologin vservo
fi
if ((systemctl)); then
  systemctl daemon-reload
  # shellcheck disable=SC2086 # one word per unit
  systemctl enable vservo.target $wanted
  ((start)) && systemctl start vservo.target
fi
echo "install: done${root:+ under $root}; units: $wanted"
