#!/usr/bin/env bash
# `simbench view` under a virtual display: start Xvfb, play an oracle episode in MuJoCo's viewer,
# and grab the screen mid-episode with ffmpeg's x11grab (the imageio-ffmpeg binary).
#   experiments/viewer_xvfb.sh [OUT_PNG]        (default results/report/viewer_xvfb.png)
# Needs Xvfb (Debian: apt-get install xvfb); neither is a simbench dependency.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-results/report/viewer_xvfb.png}"
mkdir -p "$(dirname "$out")"
display=":${XVFB_DISPLAY:-97}"
Xvfb "$display" -screen 0 1280x800x24 > /dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null || true' EXIT
sleep 2
DISPLAY="$display" timeout 300 simbench view --track general --scene 1 --detector oracle --close &
view=$!
sleep "${GRAB_AFTER_S:-25}"
ffmpeg="$(python -c 'import imageio_ffmpeg; print(imageio_ffmpeg.get_ffmpeg_exe())')"
DISPLAY="$display" "$ffmpeg" -hide_banner -loglevel error -y -f x11grab -video_size 1280x800 -i "$display" \
  -frames:v 1 "$out"
wait $view
echo "viewer ran under Xvfb; screenshot $out"
