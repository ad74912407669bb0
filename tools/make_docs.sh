#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Writes the man page and the bash completion of a built brickcast from its own --help texts, so
# they cannot drift from the flags. Usage: tools/make_docs.sh BIN MAN_OUT COMPLETION_OUT VERSION
set -euo pipefail
BIN="$1"; MAN="$2"; COMP="$3"; VERSION="$4"
commands=$("$BIN" --help | sed -n 's/^  \([a-z]\+\)  .*/\1/p')
roff() { sed -e 's/\\/\\e/g' -e 's/^\./\\\&./' -e "s/^'/\\\\\&'/"; }  # escape for man's preformatted text
{
    echo ".TH BRICKCAST 1 \"\" \"brickcast $VERSION\" \"User Commands\""
    echo ".SH NAME"
    echo "brickcast \\- render volumes larger than memory: brick stores, GLSL ray casting, adaptive sampling"
    echo ".SH SYNOPSIS"
    echo ".B brickcast"
    echo "\\fIcommand\\fR [\\fIoptions\\fR]"
    echo ".br"
    echo ".B brickcast --version"
    echo ".SH DESCRIPTION"
    echo "brickcast converts volumes (raw, NRRD, NIfTI, TIFF stacks, OpenVDB grids, generators) into bricked,"
    echo "compressed, multiresolution OpenVDB brick stores, and ray casts them with GLSL compute shaders that"
    echo "fetch only the bricks the rays touch, optionally sampling the screen adaptively. Every command takes"
    echo "\\fB--help\\fR; reporting commands print a JSON summary with \\fB--json\\fR."
    echo ".SH COMMANDS"
    echo ".nf"
    "$BIN" --help | sed -n '/^commands:/,$p' | tail -n +2 | roff
    echo ".fi"
    for c in $commands; do
        echo ".SS brickcast $c"
        echo ".nf"
        "$BIN" "$c" --help | roff
        echo ".fi"
    done
    echo ".SH ENVIRONMENT"
    echo ".TP"
    echo ".B BRICKCAST_SHADER_DIR"
    echo "read the GLSL shaders from this folder instead of those built into the binary"
    echo ".SH EXIT STATUS"
    echo "0 on success; 1 for bad input or a failed job (one error line names the file, field or value);"
    echo "2 for a bad command line; 130 when interrupted; 3 for an internal error."
    echo ".SH SEE ALSO"
    echo "The documentation installed with brickcast (README.md and docs/), e.g. /usr/share/doc/brickcast."
} > "$MAN.tmp"
mv "$MAN.tmp" "$MAN"
{
    echo "# bash completion for brickcast (generated from its --help texts by tools/make_docs.sh)"
    echo "_brickcast() {"
    echo "    local cur=\${COMP_WORDS[COMP_CWORD]} opts"
    echo "    if [ \"\$COMP_CWORD\" -eq 1 ]; then"
    echo "        COMPREPLY=(\$(compgen -W \"$(echo $commands) --help --version\" -- \"\$cur\"))"
    echo "        return"
    echo "    fi"
    echo "    case \${COMP_WORDS[1]} in"
    for c in $commands; do
        flags=$("$BIN" "$c" --help | grep -oE '(^|[ ,])--[a-z0-9][a-z0-9-]*' | sed 's/^[ ,]*//' | sort -u | tr '\n' ' ')
        echo "        $c) opts=\"${flags% }\" ;;"
    done
    echo "        *) opts=\"\" ;;"
    echo "    esac"
    echo "    if [[ \$cur == -* ]]; then COMPREPLY=(\$(compgen -W \"\$opts\" -- \"\$cur\")); else COMPREPLY=(\$(compgen -f -- \"\$cur\")); fi"
    echo "}"
    echo "complete -o filenames -F _brickcast brickcast"
} > "$COMP.tmp"
mv "$COMP.tmp" "$COMP"
