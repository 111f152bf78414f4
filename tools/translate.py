"""Fill the zh_CN .ts file from tools/zh_CN.py and compile the .qm (run after pyside6-lupdate).

Usage: python tools/translate.py   (the .ts is the project's own file, parsed with defusedxml)
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from xml.etree.ElementTree import ElementTree

import defusedxml.ElementTree as SafeET

sys.path.insert(0, str(Path(__file__).parent))
from zh_CN import ZH_CN  # noqa: E402

TS = Path(__file__).resolve().parents[1] / "waterway_gui" / "resources" / "i18n" / "waterway_zh_CN.ts"


def main() -> int:
    tree = SafeET.parse(TS)
    missing = []
    for msg in tree.getroot().iter("message"):
        src = msg.find("source").text
        tr = msg.find("translation")
        if src in ZH_CN:
            tr.text = ZH_CN[src]
            tr.attrib.pop("type", None)
        else:
            missing.append(src)
    ElementTree(tree.getroot()).write(TS, encoding="utf-8", xml_declaration=True)
    lrelease = Path(sys.executable).with_name("pyside6-lrelease")
    subprocess.run([str(lrelease) if lrelease.exists() else "pyside6-lrelease", str(TS), "-qm",
                    str(TS.with_suffix(".qm"))], check=True)
    for m in missing:
        print(f"untranslated: {m!r}")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
