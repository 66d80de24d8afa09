# bash completion of every mpog tool (installed as share/bash-completion/completions/mpog-*).
# The words come from the tool itself: `TOOL [SUBCOMMAND..] --completion-words` prints the
# subcommands and options its CLI11 definitions declare (cli/app.h), so this cannot drift from
# them. The subcommand path is the leading words that are not options.
_mpog_complete() {
  local cur="${COMP_WORDS[COMP_CWORD]}"
  local tool="${COMP_WORDS[0]}"
  local path=() i w
  for ((i = 1; i < COMP_CWORD; i++)); do
    w="${COMP_WORDS[i]}"
    [[ "$w" == -* ]] && break
    path+=("$w")
  done
  # A value after an option that takes one: complete files.
  if ((COMP_CWORD > 1)) && [[ "${COMP_WORDS[COMP_CWORD - 1]}" == --* && "$cur" != -* ]] &&
    ((${#path[@]} < COMP_CWORD - 1)); then
    COMPREPLY=($(compgen -f -- "$cur"))
    return 0
  fi
  local words
  words="$("$tool" "${path[@]}" --completion-words 2>/dev/null)" || words=""
  COMPREPLY=($(compgen -W "$words" -- "$cur"))
  return 0
}
for _mpog_tool in mpog-bench mpog-can mpog-cars-bench mpog-monitor mpog-ne-farm mpog-plan-replay \
  mpog-planner mpog-plant mpog-sim mpog-sim-bench mpog-solution-dump mpog-toy mpog-tracker \
  mpog-vesc-drive; do
  complete -F _mpog_complete "$_mpog_tool"
done
unset _mpog_tool
