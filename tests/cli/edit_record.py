#!/usr/bin/env python3
"""Edits a meshmark record as a forger would and writes it with its checksum
made anew (crc32 of the compact, key-sorted JSON without the checksum, as the
library writes it). Refuses to write anything if that recipe does not give
the input's own checksum back, so a test built on it cannot pass vacuously.

    edit_record.py IN OUT EDIT      EDIT: alpha-one | divide-salient | mask-to-code
"""
import json
import sys
import zlib


def checksum(record):
    body = {k: v for k, v in record.items() if k != "checksum"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return "crc32:%08x" % zlib.crc32(text.encode("utf-8"))


def alpha_one(rec):
    rec["params"]["alpha_detect"] = 1.0


def divide_salient(rec):
    # Where a 1 is embedded, claim an original whose salient value was lower
    # by (1 + h): the untouched mesh then reads as raised there.
    h = rec["params"]["h"]
    for p in rec["patches"]:
        if p["embedded"] == 1:
            p["salient"] /= 1 + h


def mask_to_code(rec):
    # Claim nothing was raised and let the mask say the code bits.
    code = codeword(rec)
    rec["mask"] = "".join(code[p["payload_bit"]] for p in rec["patches"])
    for p in rec["patches"]:
        p["embedded"] = 0


def codeword(rec):
    bits = rec["bits"]
    checks = [str(sum(int(r[b]) & int(bits[b]) for b in range(len(bits))) % 2) for r in rec.get("parity", [])]
    return bits + "".join(checks)


EDITS = {"alpha-one": alpha_one, "divide-salient": divide_salient, "mask-to-code": mask_to_code}


def main():
    src, dst, edit = sys.argv[1:4]
    rec = json.load(open(src, encoding="utf-8"))
    if checksum(rec) != rec.get("checksum"):
        sys.exit("edit_record.py: the checksum recipe does not reproduce %s's own checksum" % src)
    EDITS[edit](rec)
    rec["checksum"] = checksum(rec)
    with open(dst, "w", encoding="utf-8") as f:
        json.dump(rec, f, indent=1)


if __name__ == "__main__":
    main()
