#!/bin/sh
# without_python.sh COMMAND...: run COMMAND in a private mount namespace (call it through
# `unshare -m`, as root) in which no Python of this machine is left: empty folders bound over
# every Python installation and /dev/null over every Python executable and libpython.
set -e
mount --make-rprivate /
empty=$(mktemp -d)
for d in /root/.pyenv /usr/lib/python3 /usr/lib/python3.* /usr/local/lib/python3.*; do
  if [ -d "$d" ]; then mount --bind "$empty" "$d"; fi
done
for f in /usr/bin/python* /usr/local/bin/python* /usr/lib/x86_64-linux-gnu/libpython*; do
  if [ -f "$f" ]; then mount --bind /dev/null "$f"; fi
done
exec "$@"
