# The command systemd runs for a unit, for the tests that run a service as its unit would
# (tests/ops/install.sh, tests/ops/units_verify.sh). Source it.

# unit_command UNIT_FILE ENV_FILE INSTANCE: for instance INSTANCE (%i) of UNIT_FILE, with ENV_FILE
# (empty: none) as its EnvironmentFile=, sets
#   unit_env  the environment: the unit's Environment= lines, then the env file's lines over them
#             (blank lines and # comments skipped);
#   envs      the same as NAME=VALUE words (for env);
#   cmd       ExecStart as systemd expands it: %i, ${VAR} as one word, $VAR split at whitespace.
declare -A unit_env=()
unit_command() {
  local unit=$1 envfile=$2 instance=$3 line kv w exec_line k
  unit_env=()
  while IFS= read -r line; do
    kv=${line#Environment=}
    unit_env[${kv%%=*}]=${kv#*=}
  done < <(grep '^Environment=' "$unit")
  if [[ -n $envfile ]]; then
    while IFS= read -r line; do
      [[ -z $line || $line == \#* ]] && continue
      unit_env[${line%%=*}]=${line#*=}
    done <"$envfile"
  fi
  exec_line=$(sed -n 's/^ExecStart=//p' "$unit")
  exec_line=${exec_line//%i/$instance}
  cmd=()
  set -f
  for w in $exec_line; do
    if [[ $w =~ ^\$\{([A-Z_]+)\}$ ]]; then
      cmd+=("${unit_env[${BASH_REMATCH[1]}]}")
    elif [[ $w =~ ^\$([A-Z_]+)$ ]]; then
      # shellcheck disable=SC2206
      cmd+=(${unit_env[${BASH_REMATCH[1]}]})
    else
      cmd+=("$w")
    fi
  done
  set +f
  envs=()
  for k in "${!unit_env[@]}"; do envs+=("$k=${unit_env[$k]}"); done
}
