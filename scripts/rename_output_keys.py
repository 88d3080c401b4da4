#!/usr/bin/env python3
"""Copies an mskstab 0.1 output tree, rewriting the `config` records of its JSON files with the keys
of 0.2 (the table io::renamed_keys, read from src/mskstab/io/config.cpp), so that
scripts/compare_outputs.py compares a 0.1 run with a 0.2 run value by value, not by key names.

Usage: rename_output_keys.py <0.1 tree> <new copy> [<src/mskstab/io/config.cpp>]
"""
import json
import pathlib
import re
import shutil
import sys


def renamed_keys(config_cpp):
    text = config_cpp.read_text().split("kRenamedKeys[] = {")[1].split("};")[0]
    return re.findall(r'\{"([A-Za-z_.]+)", "([A-Za-z_.]+)"\}', text)


def move(config, old, new):
    o, n = old.split("."), new.split(".")
    table = config
    for part in o[:-1]:
        if not isinstance(table, dict) or part not in table:
            return
        table = table[part]
    if not isinstance(table, dict) or o[-1] not in table:
        return
    value = table.pop(o[-1])
    target = config
    for part in n[:-1]:
        target = target.setdefault(part, {})
    assert n[-1] not in target, f"both {old} and {new}"
    target[n[-1]] = value


def rewrite(node, table):
    if isinstance(node, dict):
        config = node.get("config")
        if isinstance(config, dict) and "controller" in config:
            for old, new in table:
                move(config, old, new)
        for value in node.values():
            rewrite(value, table)
    elif isinstance(node, list):
        for value in node:
            rewrite(value, table)


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    src, dst = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    cpp = pathlib.Path(sys.argv[3]) if len(sys.argv) == 4 else \
        pathlib.Path(__file__).resolve().parent.parent / "src/mskstab/io/config.cpp"
    table = renamed_keys(cpp)
    if dst.exists():
        sys.exit(f"error: {dst} exists")
    shutil.copytree(src, dst)
    files = list(dst.rglob("*.json"))
    for f in files:
        j = json.loads(f.read_text())
        rewrite(j, table)
        f.write_text(json.dumps(j, indent=2))
    print(f"{len(files)} JSON files of {dst} rewritten with {len(table)} renamed keys")


if __name__ == "__main__":
    main()
