#!/usr/bin/env bash
# Fetches MuJoCo for the `mujoco` cargo feature: downloads the pinned MuJoCo wheel from PyPI
# with `pip download` (the wheel carries libmujoco.so and the C headers) and unpacks
# libmujoco.so.<version> and include/mujoco/*.h under target/mujoco (or $CARGO_TARGET_DIR/mujoco):
#
#   target/mujoco/VERSION              the version, e.g. 3.3.7
#   target/mujoco/include/mujoco/*.h   read by crates/mujoco's build script (the field shim)
#   target/mujoco/lib/libmujoco.so     opened at run time by ppc-mujoco (dlopen)
#
# Idempotent: does nothing when that version is already unpacked (else it touches
# crates/mujoco/build.rs, so that the next cargo build compiles the shim). Then build with
# `cargo build --release -p ppc-cli --features mujoco`. PPC_MUJOCO_DIR=<dir> points the build
# at another unpacked copy with the same layout.
set -euo pipefail
version="${PPC_MUJOCO_VERSION:-3.3.7}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dest="${CARGO_TARGET_DIR:-$root/target}/mujoco"
python="${PYTHON:-python3}"

if [ -s "$dest/VERSION" ] && [ "$(cat "$dest/VERSION")" = "$version" ] &&
  [ -s "$dest/lib/libmujoco.so" ] && [ -s "$dest/include/mujoco/mujoco.h" ]; then
  echo "fetch-mujoco: MuJoCo $version already in $dest"
  exit 0
fi
case "$(uname -s)-$(uname -m)" in
  Linux-x86_64) platform=manylinux_2_28_x86_64 ;;
  Linux-aarch64) platform=manylinux_2_28_aarch64 ;;
  *) echo "fetch-mujoco: no MuJoCo wheel is pinned for $(uname -s)-$(uname -m)" >&2; exit 1 ;;
esac
wheel_dir="$(mktemp -d)"
trap 'rm -rf "$wheel_dir"' EXIT
"$python" -m pip download --quiet --no-deps --only-binary=:all: \
  --platform "$platform" --python-version 3.11 -d "$wheel_dir" "mujoco==$version"
rm -rf "$dest.partial"
mkdir -p "$dest.partial/lib" "$dest.partial/include"
"$python" - "$wheel_dir" "$dest.partial" "$version" <<'PY'
import glob, os, sys, zipfile
wheel_dir, dest, version = sys.argv[1:]
wheel = zipfile.ZipFile(glob.glob(os.path.join(wheel_dir, "mujoco-*.whl"))[0])
lib = f"mujoco/libmujoco.so.{version}"
headers = [n for n in wheel.namelist() if n.startswith("mujoco/include/mujoco/") and n.endswith(".h")]
if lib not in wheel.namelist() or not headers:
    sys.exit(f"fetch-mujoco: the wheel has no {lib} or no headers")
with open(os.path.join(dest, "lib", f"libmujoco.so.{version}"), "wb") as f:
    f.write(wheel.read(lib))
for h in headers:
    path = os.path.join(dest, "include", "mujoco", os.path.basename(h))
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(wheel.read(h))
PY
ln -s "libmujoco.so.$version" "$dest.partial/lib/libmujoco.so"
echo "$version" >"$dest.partial/VERSION"
rm -rf "$dest"
mv "$dest.partial" "$dest"
# The build script of crates/mujoco watches target/mujoco only once it exists: a newer
# timestamp on the script makes cargo run it again and find the headers.
touch "$root/crates/mujoco/build.rs"
echo "fetch-mujoco: MuJoCo $version in $dest"
