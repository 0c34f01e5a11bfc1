"""A corpus of hostile and careless input files, built on demand in a folder.

Each entry is what a careless or hostile user hands the kit: the classes of issue 11
(injection, extreme values, unbounded sizes, lost work) for every file format. The
builders write the files; the tests in ``test_fuzz_hostile.py`` run every command on
them. Entries: ``(name, builder, fragments)`` where ``fragments`` must appear in the
refusal message (the file, the field or row, the fix) — or ``None`` for input the kit
must accept.
"""
from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HEADER = "t,shoulder_pan,shoulder_lift,elbow,wrist_1,wrist_2,wrist_3"


def _motif(body: str) -> str:
    return "name: m\nduration: 4\njoints:\n  elbow:\n    offset: 1\n    terms:\n" + body


def billion_laughs(levels: int) -> str:
    lines = ['l0: &l0 "lol"']
    for k in range(1, levels + 1):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * 9) + "]")
    lines.append(f"name: laughs\nduration: 2\ndescription: *l{levels}\njoints: {{}}")
    return "\n".join(lines) + "\n"


MOTIFS = {
    # name: (text, fragments of the refusal, or None when the file is fine)
    "billion_laughs": (billion_laughs(9), ["description", "expected text"]),
    "billion_laughs_deep": (billion_laughs(14), ["aliases"]),
    "nested_20000": ("name: n\nduration: 2\njoints: " + "[" * 20000 + "]" * 20000 + "\n", ["nested more than"]),
    "nested_block": ("name: n\nduration: 2\njoints:\n" + "".join("  " * k + f"k{k}:\n" for k in range(1, 400)),
                     ["nested more than"]),
    "int_5000_digits": ("name: n\nduration: " + "9" * 5000 + "\njoints: {}\n", ["line 2", "digits"]),
    "duration_1e308": ("name: n\nduration: 1e308\njoints: {elbow: {offset: 1}}\n", ["duration", "86400"]),
    "duration_1e9": ("name: n\nduration: 1e9\njoints: {elbow: {offset: 1}}\n", ["duration", "86400"]),
    "duration_inf": ("name: n\nduration: .inf\njoints: {elbow: {offset: 1}}\n", ["duration", "finite"]),
    "freq_1e300": (_motif("      - {amp: 0.1, freq: 1e300}\n"), ["joints.elbow.terms[0].freq", "250"]),
    "phase_complex": (_motif("      - {amp: 0.1, freq: 0.2, phase: '(-1)**0.5'}\n"),
                      ["terms[0].phase", "not a real number"]),
    "power_tower": (_motif("      - {amp: '((((10**64)**64)**64)**64)**64', freq: 0.2}\n"),
                    ["terms[0].amp", "too large"]),
    "exponent_chain": (_motif("      - {amp: '9**9**9**9', freq: 0.2}\n"), ["terms[0].amp", "exponent"]),
    "expression_200k": (_motif("      - {amp: '" + "1+" * 100000 + "1', freq: 0.2}\n"), ["terms[0].amp", "too long"]),
    "literal_5000_digits": (_motif("      - {amp: '" + "7" * 150 + "', freq: 0.2}\n"), ["terms[0].amp", "digits"]),
    "eval_attempt": (_motif("      - {amp: '__import__(\"os\").getcwd()', freq: 0.2}\n"), ["terms[0].amp", "expected"]),
    "python_tag": ("name: !!python/object/apply:os.system ['touch PWNED']\nduration: 2\njoints: {}\n",
                   ["not valid YAML", "line 1"]),
    "unhashable_key": ("? [a, b]\n: 1\nname: n\n", ["not valid YAML"]),
    "top_level_list": ("- name: n\n- duration: 2\n", ["expected a mapping"]),
    "empty": ("", ["expected a mapping"]),
    "binary": (None, ["UTF-8"]),
    "name_200k": ("name: " + "x" * 200000 + "\nduration: 2\njoints: {elbow: {offset: 1}}\n", ["name", "200"]),
    "name_newline": ("name: \"a\\nROBOT = 'ur:10.0.0.1'\"\nduration: 2\njoints: {elbow: {offset: 1}}\n",
                     ["name", "one line"]),
    "huge_file": ("name: n\nduration: 2\njoints: {}\n" + "# padding\n" * 600000, ["bytes"]),
    # accepted: names are text, whatever YAML 1.1 thought of them
    "name_yes": ("name: yes\nduration: 2\njoints: {elbow: {offset: 1, terms: [{amp: 0.05, freq: 0.25}]}}\n", None),
    "name_no": ("name: no\nduration: 2\njoints: {elbow: {offset: 1, terms: [{amp: 0.05, freq: 0.25}]}}\n", None),
}


def write_motifs(folder: Path) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, (text, fragments) in MOTIFS.items():
        p = folder / f"{name}.yaml"
        if text is None:
            p.write_bytes(b"\xff\xfe\x00name: \x00\x81\x82")
        else:
            p.write_text(text, encoding="utf-8")
        out[name] = (p, fragments)
    return out


def _rows(n=50, dt=0.002):
    t = np.arange(n) * dt
    q = np.tile([np.pi, -1.9, 1.0, -0.65, -np.pi / 2, 0.0], (n, 1))
    q[:, 2] += 0.01 * np.sin(t)
    return np.column_stack([t, q])


def write_trajectories(folder: Path) -> dict:
    """Trajectory files (csv, txt, npy). Fragments name the row or the problem."""
    folder.mkdir(parents=True, exist_ok=True)
    good = _rows()
    out = {}

    def text(name, body, fragments):
        p = folder / name
        p.write_text(body, encoding="utf-8")
        out[name] = (p, fragments)

    lines = [",".join(f"{x:.9g}" for x in r) for r in good]
    text("nan.csv", HEADER + "\n" + "\n".join(lines[:3]) + "\n0.006,0,0,nan,0,0,0\n", ["row 5", "elbow"])
    text("cell_200k.csv", HEADER + "\n" + lines[0] + "\n0.002," + "1" * 200000 + ",0,0,0,0,0\n",
         ["row 3", "longer than"])
    text("header.csv", "time,a,b\n" + "\n".join(lines) + "\n", ["row 1", "header"])
    text("backwards.csv", HEADER + "\n" + lines[1] + "\n" + lines[0] + "\n", ["row 3", "does not increase"])
    text("six_columns.csv", HEADER + "\n" + "0,0,0,0,0,0\n", ["row 2", "7 values"])
    text("words.txt", "0 0 0 0 0 0 0\n0.002 a b c d e f\n", ["row 2", "numbers"])
    text("one_row.txt", "0 0 0 0 0 0 0\n", ["two samples"])
    text("gap_1e12.txt", "0 3.14159 -1.9 1 -0.65 -1.5708 0\n1e12 3.14159 -1.9 1 -0.65 -1.5708 0\n", None)
    text("huge_values.csv", HEADER + "\n0,1e308,0,0,0,0,0\n0.002,-1e308,0,0,0,0,0\n", ["row 2", "radians"])
    text("degrees.txt", "0 180 -90 45 0 0 0\n0.002 180 -90 45 0 0 0\n", ["row 1", "shoulder_pan", "radians"])
    text("exponents.csv", HEADER + "\n0,1e999,0,0,0,0,0\n0.002,0,0,0,0,0,0\n", ["row 2", "not a number"])
    np.save(folder / "complex.npy", good.astype(complex) + 1j)
    out["complex.npy"] = (folder / "complex.npy", ["complex"])
    np.save(folder / "pickled.npy", np.array([{"a": 1}] * 7, dtype=object).reshape(1, 7), allow_pickle=True)
    out["pickled.npy"] = (folder / "pickled.npy", ["not a readable .npy"])
    np.save(folder / "shape.npy", np.zeros((5, 6)))
    out["shape.npy"] = (folder / "shape.npy", ["N×7"])
    np.save(folder / "strings.npy", np.array([["a"] * 7] * 3))
    out["strings.npy"] = (folder / "strings.npy", ["expected numbers"])
    (folder / "truncated.npy").write_bytes((folder / "shape.npy").read_bytes()[:90])
    out["truncated.npy"] = (folder / "truncated.npy", ["not a readable .npy"])
    return out


def write_keypoints(folder: Path) -> dict:
    """Keypoint folders (OpenPose --write_json)."""
    out = {}
    person = {"pose_keypoints_2d": [1.0] * 75}

    def clip(name, files, fragments):
        d = folder / name
        d.mkdir(parents=True, exist_ok=True)
        for fname, body in files.items():
            (d / fname).write_text(body if isinstance(body, str) else json.dumps(body))
        out[name] = (d, fragments)

    frame = "clip_{:012d}_keypoints.json"
    clip("deep_100000", {frame.format(0): '{"people": ' + "[" * 100000 + "]" * 100000 + "}"}, ["nested"])
    clip("far_frame", {frame.format(0): {"people": [person]}, frame.format(999999999999): {"people": [person]}},
         ["999999999999", "frames"])
    clip("not_json", {frame.format(0): "{people: oops"}, ["not valid JSON"])
    clip("people_text", {frame.format(0): {"people": "everyone"}}, ["people"])
    clip("strings", {frame.format(0): {"people": [{"pose_keypoints_2d": ["x"] * 75}]}}, ["numbers"])
    clip("infinite", {frame.format(0): '{"people": [{"pose_keypoints_2d": [1e999' + ", 1" * 74 + "]}]}"},
         ["infinite"])
    clip("big_int", {frame.format(0): '{"people": [{"pose_keypoints_2d": [' + "9" * 5000 + ', 1]}]}'},
         ["JSON"])
    clip("empty", {}, ["no <name>"])
    return out


def write_csv_sheet(folder: Path, material, sequence, prefix=""):
    folder.mkdir(parents=True, exist_ok=True)
    if material is not None:
        with open(folder / f"{prefix}Material.csv", "w", newline="") as f:
            csv.writer(f).writerows([["Name", "Motif", "Args"], *material])
    if sequence is not None:
        with open(folder / f"{prefix}Sequence.csv", "w", newline="") as f:
            csv.writer(f).writerows([["Material", "Duration", "Music", "Lighting", "Notes"], *sequence])
    return folder


INJECTION = 'x"+str(__import__("pathlib").Path("PWNED").touch())+"'


def write_sheets(folder: Path) -> dict:
    """Cue sheets (CSV folders and .xlsx) beside a ``motifs/`` folder with one short motif."""
    motifs = folder / "motifs"
    motifs.mkdir(parents=True, exist_ok=True)
    (motifs / "sway.yaml").write_text("name: sway\nduration: 4\njoints:\n  elbow: {offset: 1, terms: "
                                      "[{amp: 0.05, freq: 0.25}]}\n")
    shutil.copy(ROOT / "motifs" / "still.yaml", motifs / "still.yaml")
    out = {}
    mat = [("Sway", "sway", "None")]

    def sheet(name, material, sequence, fragments, prefix=""):
        out[name] = (write_csv_sheet(folder / name, material, sequence, prefix), fragments)

    sheet("speed_tiny", [("Sway", "sway", "speed:1e-300")], [("Sway", "", "", "", "")],
          ["tab Material, row 2, column Args", "speed"])
    sheet("speed_huge", [("Sway", "sway", "speed:1e300,amp:1e300")], [("Sway", "", "", "", "")],
          ["column Args", "outside"])
    sheet("cell_200k", mat, [("Sway", "4", "", "", "x" * 200000)], ["Sequence.csv", "row"])
    sheet("duration_1e9", mat, [("Sway", "1e9", "", "", "")], ["tab Sequence, row 2, column Duration"])
    sheet("duration_hms", mat, [("Sway", "99999:00:00", "", "", "")], ["row 2, column Duration"])
    sheet("too_long_show", mat, [("Sway", "23:00:00", "", "", ""), ("Sway", "2:00:00", "", "", "")],
          ["24 h"])
    sheet("rows_20000", mat, [("Sway", "4", "", "", "")] * 20000, ["more than 10000 rows"])
    sheet("only_material", mat, None, ["Sequence"])
    sheet("seconds_huge", [("Rest", "break", "seconds:1e300")], [("Rest", "", "", "", "")], ["Args", "seconds"])
    sheet("osc_injection", mat, [("Sway", "4", "", "/eos/cue/1/fire; /x#y", "")], ["Lighting"])
    # accepted: hostile text is only ever shown, escaped
    sheet("html_cues", [("<script>alert(1)</script>", "sway", "None")],
          [("<script>alert(1)</script>", "4", "", "<img src=x onerror=alert(1)>",
            "[click](javascript:alert(1)) **$x$** <b>bold</b>")], None)
    sheet(INJECTION, mat, [("Sway", "4", "", "", "")], None)
    (folder / "outside.wav").write_bytes(b"RIFF")
    sheet("music_outside", mat, [("Sway", "4", "../outside.wav", "", "")], None)
    return out


def write_xlsx_sheets(folder: Path) -> dict:
    import datetime
    import zipfile

    import openpyxl

    out = {}
    wb = openpyxl.Workbook()
    m = wb.active
    m.title = "Material"
    m.append(["Name", "Motif", "Args"])
    m.append(["Sway", "sway", "None"])
    s = wb.create_sheet("Sequence")
    s.append(["Material", "Duration", "Music", "Lighting", "Notes"])
    s.append(["Sway", datetime.time(0, 0, 6), None, None, None])           # h:mm:ss, as spreadsheets hold it
    s["B2"].number_format = "h:mm:ss"
    s.append(["Sway", datetime.timedelta(seconds=5), None, None, None])
    wb.save(folder / "time_cells.xlsx")
    out["time_cells.xlsx"] = (folder / "time_cells.xlsx", None)
    # a workbook whose sheet XML inflates to 100 MB (a zip bomb made of blanks)
    shutil.copy(folder / "time_cells.xlsx", folder / "inflates.xlsx")
    with zipfile.ZipFile(folder / "inflates.xlsx", "a", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("xl/padding.xml", b" " * (100 * 1024 * 1024))
    out["inflates.xlsx"] = (folder / "inflates.xlsx", ["inflates"])
    (folder / "not_a_zip.xlsx").write_bytes(b"PK\x03\x04 not really")
    out["not_a_zip.xlsx"] = (folder / "not_a_zip.xlsx", ["not a readable .xlsx"])
    return out
