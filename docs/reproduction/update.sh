#!/usr/bin/env bash
# Refresh the committed full-scale record while the studies grow: export each study's compact
# record (runs.csv, averaged.nc) into docs/reproduction/<study>-full/ and redraw its figures
# from that record alone (fig02 ... fig25 and the Froude versions *_fr, PNG only; not those of
# the snapshot figures 16 and 19, which have no speed axis). It exports with --merge: the
# runs of the committed record that the study no longer holds are kept (a study holding them
# all is exported alone), so a study of new seeds alone adds them. Nothing else: no runs are
# started, nothing is committed. Then `python docs/reproduction/claims.py` rewrites
# claims.toml from the refreshed records.
#
#   docs/reproduction/update.sh [SPEED_STUDY_DIR [DEPTH_STUDY_DIR]]
#
# Defaults: $GRAINDRAG_STUDIES/paper-speed and $GRAINDRAG_STUDIES/paper-depth
# (GRAINDRAG_STUDIES defaults to graindrag-studies, where `graindrag sweep` puts them).
# A study directory that does not exist yet is skipped. GRAINDRAG_CMD overrides the command
# (default: graindrag). Extra export options (e.g. --coarsen 2) via GRAINDRAG_EXPORT_OPTS.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
studies="${GRAINDRAG_STUDIES:-graindrag-studies}"
speed="${1:-$studies/paper-speed}"
depth="${2:-$studies/paper-depth}"
read -r -a cmd <<< "${GRAINDRAG_CMD:-graindrag}"
read -r -a opts <<< "${GRAINDRAG_EXPORT_OPTS:-}"

for pair in "paper-speed-full=$speed" "paper-depth-full=$depth"; do
    name="${pair%%=*}"
    study="${pair#*=}"
    if [[ ! -d "$study/runs" ]]; then
        echo "$name: skipped, no runs in $study" >&2
        continue
    fi
    out="$here/$name"
    "${cmd[@]}" export-study "$study" --out-dir "$out" --merge "${opts[@]}"
    "${cmd[@]}" figures "$out" --out-dir "$out"
    "${cmd[@]}" figures "$out" --vs fr --out-dir "$out"
    rm -f "$out"/fig*.pdf  # PNGs are committed; the PDFs of snapshots run to megabytes
    # the snapshot figures have no speed axis: their Froude versions are the same pictures
    rm -f "$out"/fig16_fr.png "$out"/fig19_fr.png
done
