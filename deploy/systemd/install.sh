#!/usr/bin/env bash
# Installs the Cairn stack as systemd units (deploy/systemd/README.md): the `cairn` user and
# group, the release binaries, the configs and robot files under /etc/cairn, the units and their
# shared drop-in; then reloads systemd. Run from anywhere, as root, after
# `cargo build --release --workspace --bins`.
set -euo pipefail

usage() {
    cat <<'EOF'
Usage: deploy/systemd/install.sh [--prefix DIR] [--root DIR] [--from DIR] [--enable] [--dry-run]

  --prefix DIR  where the binaries go, DIR/bin (default /usr/local); the units' ExecStart=
                lines are rewritten to match
  --root DIR    install below DIR instead of / (a staging tree or an image): no user is
                created and systemd is not reloaded
  --from DIR    take the binaries from DIR (default target/release of this repository)
  --enable      also `systemctl enable cairn.target` (start at boot)
  --dry-run     print every step, change nothing
EOF
}

prefix=/usr/local
root=
from=
enable=0
dry=0
while [ $# -gt 0 ]; do
    case "$1" in
        --prefix) [ $# -ge 2 ] || { echo "install.sh: --prefix needs a directory" >&2; exit 2; }; prefix=$2; shift 2 ;;
        --from) [ $# -ge 2 ] || { echo "install.sh: --from needs a directory" >&2; exit 2; }; from=$2; shift 2 ;;
        --root) [ $# -ge 2 ] || { echo "install.sh: --root needs a directory" >&2; exit 2; }; root=$2; shift 2 ;;
        --enable) enable=1; shift ;;
        --dry-run) dry=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "install.sh: unknown option \`$1\`" >&2; usage >&2; exit 2 ;;
    esac
done
case "$prefix" in
    /*) ;;
    *) echo "install.sh: --prefix \`$prefix\` must be an absolute path (the units name it)" >&2; exit 2 ;;
esac

here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
from=${from:-$repo/target/release}
bin_dir=$prefix/bin
etc=/etc/cairn
unit_dir=/etc/systemd/system
binaries=(cairn cairn-sim cairn-motor-driver cairn-controller cairn-perception cairn-planner cairn-recorder cairn-supervisor)
# Paths relative to the repository, installed at the same place under /etc/cairn, so every
# relative path inside them (robot_config = "../robots/llama/llama.toml") holds there too.
configs=(
    deploy/robot-sim.toml deploy/robot-driver.toml deploy/robot-controller.toml deploy/robot-recorder.toml
    deploy/launch/robot.toml
    services/perception/perception.toml services/planner/planner.toml
    robots/llama/llama.toml robots/llama/llama.urdf
)
while IFS= read -r f; do configs+=("${f#"$repo"/}"); done < <(find "$repo/services/sim/courses" -type f -name '*.toml' | sort)

run() {
    echo "+ $*"
    [ "$dry" = 1 ] || "$@"
}

missing=()
for b in "${binaries[@]}"; do
    [ -x "$from/$b" ] || missing+=("$b")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "install.sh: not in $from: ${missing[*]}; run \`cargo build --release --workspace --bins\` in $repo first (or name the binaries' folder with --from)" >&2
    exit 1
fi
for f in "${configs[@]}"; do
    [ -f "$repo/$f" ] || { echo "install.sh: $repo/$f is missing (a config the units name)" >&2; exit 1; }
done
if [ "$dry" = 0 ] && [ "$(id -u)" != 0 ] && [ -z "$root" ]; then
    echo "install.sh: must run as root (it creates the cairn user and writes $etc and $unit_dir); try --dry-run, or --root DIR for a staging tree" >&2
    exit 1
fi

# The user and group owning the shared memory. A system user: logind's RemoveIPC= (on by
# default) removes the IPC of ordinary users when their last session ends, never of these.
if [ -z "$root" ]; then
    getent group cairn >/dev/null || run groupadd --system cairn
    getent passwd cairn >/dev/null || run useradd --system --gid cairn --home-dir /var/lib/cairn --no-create-home --shell /usr/sbin/nologin --comment "Cairn locomotion stack" cairn
    if [ -d /tmp/cairn ] && [ "$(stat -c %U /tmp/cairn)" != cairn ]; then
        echo "install.sh: warning: /tmp/cairn belongs to $(stat -c %U /tmp/cairn), not cairn: the units cannot create their deployment there until it is removed (after stopping what uses it)" >&2
    fi
fi

for b in "${binaries[@]}"; do
    run install -D -m 0755 "$from/$b" "$root$bin_dir/$b"
done

# An operator's edit of an installed config is kept: the new version goes beside it as .new.
for f in "${configs[@]}"; do
    dst=$root$etc/$f
    if [ -f "$dst" ] && ! cmp -s "$repo/$f" "$dst"; then
        echo "install.sh: keeping the edited $dst; the shipped version is $dst.new"
        dst=$dst.new
    fi
    run install -D -m 0644 "$repo/$f" "$dst"
done

units=(cairn.target "$here"/cairn-*.service)
for u in "${units[@]}"; do
    u=$(basename "$u")
    if [ "$prefix" = /usr/local ]; then
        run install -D -m 0644 "$here/$u" "$root$unit_dir/$u"
    else
        echo "+ sed 's#/usr/local/bin/#$bin_dir/#g' $here/$u > $root$unit_dir/$u"
        [ "$dry" = 1 ] || { mkdir -p "$root$unit_dir" && sed "s#/usr/local/bin/#$bin_dir/#g" "$here/$u" > "$root$unit_dir/$u" && chmod 0644 "$root$unit_dir/$u"; }
    fi
done
run install -D -m 0644 "$here/cairn-.service.d/10-cairn.conf" "$root$unit_dir/cairn-.service.d/10-cairn.conf"

if [ -n "$root" ]; then
    echo "installed below $root: create the cairn user and run \`systemctl daemon-reload\` on the target system"
elif [ ! -d /run/systemd/system ]; then
    echo "install.sh: warning: systemd is not running here; run \`systemctl daemon-reload\` once it is" >&2
else
    run systemctl daemon-reload
    [ "$enable" = 0 ] || run systemctl enable cairn.target
    echo "installed: \`systemctl start cairn.target\` starts the stack, \`journalctl -f -u 'cairn-*'\` follows it"
fi
