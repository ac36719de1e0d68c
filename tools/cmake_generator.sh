# Sourced by the build scripts: `generator_for DIR` sets the array `generator` to -G Ninja for a
# new build folder when ninja is installed (tools/setup.sh installs it): Ninja starts a file as
# soon as what it needs is built, where make waits for whole targets. A folder keeps the
# generator it was first configured with.
generator_for() {
  generator=()
  if [ ! -f "$1/CMakeCache.txt" ] && command -v ninja >/dev/null; then generator=(-G Ninja); fi
}
