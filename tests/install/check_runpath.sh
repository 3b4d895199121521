#!/usr/bin/env bash
# check_runpath.sh DIR...: every ELF file under the DIRs has only RUNPATH/RPATH entries that
# are absolute or start with $ORIGIN. An empty entry (a trailing ':') or a relative one is
# read by the dynamic loader as (relative to) the working directory, so any library placed
# there would run inside the program (issue 13, defect 12). Prints each offender; exit 1.
set -uo pipefail
bad=0
checked=0
while IFS= read -r -d '' f; do
  head -c 4 "$f" 2>/dev/null | grep -q $'\x7fELF' || continue
  checked=$((checked + 1))
  paths=$(readelf -d "$f" 2>/dev/null | sed -n 's/.*(\(RUNPATH\|RPATH\)).*\[\(.*\)\]$/\2/p')
  while IFS= read -r value; do
    [ -z "$value" ] && continue
    # Split at ':' keeping empty fields (a leading, trailing or doubled ':').
    IFS=':' read -r -a entries <<< "$value:"
    for entry in "${entries[@]}"; do
      case "$entry" in
        /*|'$ORIGIN'|'$ORIGIN/'*) ;;
        *) echo "$f: RUNPATH '$value' has the entry '${entry}' (empty or relative: the working directory)"; bad=1 ;;
      esac
    done
  done <<< "$paths"
done < <(find "$@" -type f -print0)
echo "check_runpath: $checked ELF files checked under $*"
[ "$checked" -gt 0 ] || { echo "check_runpath: no ELF file found"; exit 1; }
exit $bad
