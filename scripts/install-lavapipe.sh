#!/usr/bin/env bash
# Installs lavapipe, Vulkan's software rasterizer (Debian package mesa-vulkan-drivers), so that
# wgpu has a real adapter on a machine without a GPU. On Debian 12 (bookworm) it takes Mesa 25.0
# from bookworm-backports: its llvmpipe runs the sweep kernels faster than bookworm's own Mesa
# 22.3, compiles the table kernel in seconds rather than half a minute, and runs shader loops out
# (docs/gpu.md). Elsewhere, or where backports cannot be installed from, the distribution's own.
# Needs root (apt-get).
#
# The backports source is derived from the machine's own apt configuration: the mirror URI of
# its bookworm `main` entry (one-line `deb` entries in /etc/apt/sources.list and
# /etc/apt/sources.list.d/*.list, or deb822 stanzas in /etc/apt/sources.list.d/*.sources), written
# again with the suite bookworm-backports. So it uses whatever mirror the machine already trusts.
#
#   scripts/install-lavapipe.sh                                  # then: target/release/hevx adapters
#   scripts/install-lavapipe.sh --print-backports-source [FILE...]
#       prints the backports entry it would write (from FILE..., default the machine's sources)
#       and installs nothing; exits 1 when no bookworm `main` entry is found.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive

# The machine's apt source files, in the order apt reads them.
default_sources() {
  local f
  [ -f /etc/apt/sources.list ] && echo /etc/apt/sources.list
  for f in /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] && echo "$f"
  done
  return 0
}

# Prints `deb [signed-by=KEY] URI bookworm-backports main` (signed-by only when the bookworm
# entry names a key) for the first bookworm `main` entry found in the files given; fails when
# there is none. Files ending in .sources are read as deb822 stanzas, the others as one-line
# entries.
backports_source() {
  local f out
  for f in "$@"; do
    [ -r "$f" ] || continue
    case "$f" in
      *.sources) out=$(deb822_bookworm_main "$f") ;;
      *) out=$(one_line_bookworm_main "$f") ;;
    esac
    if [ -n "$out" ]; then
      echo "$out"
      return 0
    fi
  done
  return 1
}

# One-line entries: `deb [opt=value ...] URI SUITE COMPONENT...`, comments after `#`.
one_line_bookworm_main() {
  awk '
    { sub(/#.*/, "") }
    $1 != "deb" { next }
    {
      i = 2; key = ""
      if ($2 ~ /^\[/) {
        opts = ""
        for (; i <= NF; i++) { opts = opts " " $i; if ($i ~ /\]$/) { i++; break } }
        gsub(/[\[\]]/, "", opts)
        n = split(opts, o, " ")
        for (j = 1; j <= n; j++) if (o[j] ~ /^signed-by=/) key = substr(o[j], 11)
      }
      uri = $i; suite = $(i + 1)
      if (suite != "bookworm") next
      for (j = i + 2; j <= NF; j++) if ($j == "main") { emit(uri, key); exit }
    }
    function emit(uri, key) {
      if (key != "") printf "deb [signed-by=%s] %s bookworm-backports main\n", key, uri
      else printf "deb %s bookworm-backports main\n", uri
    }
  ' "$1"
}

# deb822 stanzas: fields `Types`, `URIs`, `Suites`, `Components`, `Signed-By`, `Enabled`,
# separated by blank lines; comment lines start with `#`; a continuation line starts with space.
deb822_bookworm_main() {
  awk '
    function reset() { types = ""; uris = ""; suites = ""; comps = ""; key = ""; enabled = "yes"; last = "" }
    function has(list, word,   n, w, j) { n = split(list, w, /[ \t]+/); for (j = 1; j <= n; j++) if (w[j] == word) return 1; return 0 }
    function check(   n, u) {
      if (enabled != "no" && has(types, "deb") && has(suites, "bookworm") && has(comps, "main") && uris != "") {
        n = split(uris, u, /[ \t]+/)
        for (j = 1; j <= n; j++) if (u[j] != "") break
        if (key != "" && key !~ /^-/ && key !~ / /) printf "deb [signed-by=%s] %s bookworm-backports main\n", key, u[j]
        else printf "deb %s bookworm-backports main\n", u[j]
        found = 1; exit
      }
    }
    BEGIN { reset() }
    /^#/ { next }
    /^[ \t]*$/ { check(); reset(); next }
    /^[ \t]/ { v = $0; sub(/^[ \t]+/, "", v); if (last == "uris") uris = uris " " v; else if (last == "suites") suites = suites " " v; else if (last == "comps") comps = comps " " v; next }
    {
      name = tolower($0); sub(/:.*/, "", name)
      v = $0; sub(/^[^:]*:[ \t]*/, "", v); sub(/[ \t]+$/, "", v)
      last = ""
      if (name == "types") types = v
      else if (name == "uris") { uris = v; last = "uris" }
      else if (name == "suites") { suites = v; last = "suites" }
      else if (name == "components") { comps = v; last = "comps" }
      else if (name == "signed-by") key = v
      else if (name == "enabled") enabled = tolower(v)
    }
    END { if (!found) check() }
  ' "$1"
}

if [ "${1:-}" = --print-backports-source ]; then
  shift
  if [ $# -eq 0 ]; then
    mapfile -t files < <(default_sources)
    set -- "${files[@]}"
  fi
  if ! backports_source "$@"; then
    echo "no bookworm \`main\` entry in: $*" >&2
    exit 1
  fi
  exit 0
fi

installed() { dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true; }
have=$(installed)
if [ -n "$have" ] && [ "${have%%.*}" -ge 25 ] 2>/dev/null; then
  echo "lavapipe: mesa-vulkan-drivers $have (already installed)"
  exit 0
fi

codename=$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")
if [ "$codename" = bookworm ]; then
  list=/etc/apt/sources.list.d/hevx-bookworm-backports.list
  if [ ! -f "$list" ]; then
    mapfile -t files < <(default_sources)
    if entry=$(backports_source "${files[@]}"); then
      echo "$entry" >"$list"
    else
      echo "lavapipe: no bookworm \`main\` entry in the apt sources to derive bookworm-backports from" >&2
    fi
  fi
  if [ -f "$list" ] && apt-get update -qq &&
    apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers libvulkan1 >/dev/null; then
    echo "lavapipe: mesa-vulkan-drivers $(installed) (bookworm-backports)"
    exit 0
  fi
  echo "lavapipe: bookworm-backports could not be installed from; taking bookworm's own Mesa" >&2
  rm -f "$list"
fi
if [ -z "$have" ]; then
  apt-get update -qq
  apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
fi
echo "lavapipe: mesa-vulkan-drivers $(installed)"
