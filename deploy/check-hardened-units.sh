#!/usr/bin/env bash
# Runs the pipeline under the hardened systemd units on a machine whose PID 1 is not
# systemd (a CI runner, a container): boots systemd with systemd-nspawn in a throw-away
# overlay of this machine's root, installs with deploy/install.sh --config CONFIG
# --start (CONFIG: configs/sim.toml unless given), and after 100 s reports each unit's
# state and restarts, every vservo process that runs (so a host of a split pipeline
# shows that it runs its half only), and, where the host runs the camera, the
# simulated robot's pose (from the camera's frames, read as user vservo). Nothing
# outside the overlay changes.
#
#   sudo deploy/check-hardened-units.sh [OUT_DIR]     (default out/hardened-units)
#   sudo CONFIG=configs/two-host-robot.toml deploy/check-hardened-units.sh out/robot-half
#
# Needs root, systemd-nspawn (Debian: systemd-container), overlayfs, and the release
# build: cargo build --release --workspace --bins && cargo build --release -p vs-camera --example grab_frame
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
out=$(realpath -m "${1:-out/hardened-units}")
for f in target/release/vservo target/release/examples/grab_frame; do
  [ -x "$f" ] || { echo "check: $f missing; build first (see the header)" >&2; exit 2; }
done
command -v systemd-nspawn >/dev/null || { echo "check: systemd-nspawn missing (apt-get install systemd-container)" >&2; exit 2; }
mkdir -p "$out"; rm -f "$out"/*
chmod 0777 "$out"
work=$(mktemp -d /tmp/vservo-nspawn.XXXXXX)
mkdir -p "$work/upper" "$work/work" "$work/root"
mount -t overlay overlay -o "lowerdir=/,upperdir=$work/upper,workdir=$work/work" "$work/root"
cleanup() { umount "$work/root" 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
# A machine id of its own (systemd-nspawn refuses the host's), and the check as a unit.
systemd-id128 new > "$work/root/etc/machine-id"
cat > "$work/root/usr/local/sbin/vservo-check" <<SCRIPT
#!/bin/bash
exec > /out/inside.log 2>&1
set -x
cd "$repo"
bash deploy/install.sh --config ${CONFIG:-configs/sim.toml} --start
for t in 3 40 100; do
  [ -e /etc/systemd/system/vservo-camera.service ] || { sleep \$((t - \${last:-0})); last=\$t; continue; }
  sleep \$((t - \${last:-0})); last=\$t
  runuser -u vservo -- target/release/examples/grab_frame vservo_sim_ /tmp/frame-\$t.png > /out/pose-\$t.txt 2>&1
  cp /tmp/frame-\$t.png /out/ 2>/dev/null || true
done
ps -eo user,pid,comm,args | grep -E '[v]s-(camera|vision|control|drive|link)' > /out/processes.txt || true
for u in camera vision control drive link; do
  [ -e /etc/systemd/system/vservo-\$u.service ] || continue
  pid=\$(systemctl show -p MainPID --value vservo-\$u)
  sched=\$(chrt -p "\$pid" 2>&1 | tr '\n' ' '; grep Cpus_allowed_list /proc/\$pid/status)
  echo "vservo-\$u \$(systemctl show -p ActiveState -p NRestarts -p ExecMainStatus vservo-\$u | sort | tr '\n' ' ') | \$sched" >> /out/units.txt
done
journalctl --no-pager -u 'vservo-*' > /out/journal.txt
systemctl stop vservo.target
systemctl poweroff
SCRIPT
chmod 0755 "$work/root/usr/local/sbin/vservo-check"
cat > "$work/root/etc/systemd/system/vservo-check.service" <<UNIT
[Unit]
Description=run the hardened vservo units and report
After=multi-user.target
[Service]
Type=oneshot
ExecStart=/usr/local/sbin/vservo-check
[Install]
WantedBy=multi-user.target
UNIT
mkdir -p "$work/root/etc/systemd/system/multi-user.target.wants"
ln -sf /etc/systemd/system/vservo-check.service "$work/root/etc/systemd/system/multi-user.target.wants/vservo-check.service"
timeout 300 systemd-nspawn --directory="$work/root" --boot --machine=vservo-check --register=no \
  --link-journal=no --keep-unit --bind="$out:/out" --console=pipe > "$out/nspawn.log" 2>&1 || true
echo "the units after 100 s:"
cat "$out/units.txt"
echo "the vservo processes running then:"
cat "$out/processes.txt"
for t in 3 40 100; do echo "t = $t s: $(cat "$out/pose-$t.txt" 2>/dev/null)"; done
grep -h -i -E "EPERM|denied|SIGSYS|Operation not permitted" "$out/journal.txt" || echo "no permission errors in the units' journal"
