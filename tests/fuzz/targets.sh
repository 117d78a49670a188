# Which files each fuzz target reads (sourced by run-sanitized.sh and run-fuzz.sh).
TARGETS="obj ply off stl gltf draco record"
# target_files TARGET DIR: the files under DIR a target reads, by extension
target_files() {
  local t=$1 dir=$2
  case "$t" in
    obj|ply|off|stl) find "$dir" -type f -iname "*.$t" ;;
    gltf) find "$dir" -type f \( -iname '*.glb' -o -iname '*.gltf' \) ;;
    draco) find "$dir" -type f -iname '*.drc' ;;
    record) find "$dir" -type f -iname '*.json' ;;
  esac
}
