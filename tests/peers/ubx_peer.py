#!/usr/bin/env python3
"""An independent UBX peer for the interop test (tests/interop_ubx.rs), built on pyubx2.

Written independently of the Rust codec: pyubx2 does the framing, the checksums and the scaling.

Usage:
  ubx_peer.py decode IN.ubx
      Reads every UBX message in IN.ubx with pyubx2's UBXReader (errors raise) and prints one JSON
      object per NAV-RELPOSNED message on stdout: every attribute pyubx2 decoded, floats as their
      Python repr strings (so that no JSON float parser rounds them), integers as integers.
  ubx_peer.py generate SEED COUNT OUT.ubx
      Builds COUNT NAV-RELPOSNED messages from seeded random raw field values with
      UBXMessage('NAV', 'NAV-RELPOSNED', GET, ...), interleaved with NAV-PVT, NAV-STATUS and
      NAV-POSLLH messages (pyubx2) and NMEA GGA/RMC sentences (pynmeagps), writes the byte stream
      to OUT.ubx and prints the expected events in stream order, one JSON object a line:
      {"kind": "relposned", <raw wire integers>}, {"kind": "ubx", "class": C, "id": I} or
      {"kind": "nmea"}.

pyubx2 takes scaled values on input and converts them with int(value / scale), which truncates
toward zero (0.3 / 0.1 = 2.9999999999999996 -> 2). The generator therefore nudges every scaled
value until pyubx2's conversion gives the intended raw integer, and checks every raw field of the
payload it built (struct.unpack) before writing it.
"""

import json
import math
import random
import struct
import sys

from pynmeagps import NMEAMessage
from pynmeagps import GET as NMEA_GET
from pyubx2 import GET, UBXMessage, UBXReader
from pyubx2.ubxtypes_core import ERR_RAISE, UBX_PROTOCOL

I32 = (-(2**31), 2**31 - 1)
U32 = (0, 2**32 - 1)
FLAG_BITS = [
    "gnssFixOK",
    "diffSoln",
    "relPosValid",
    "carrSoln",
    "isMoving",
    "refPosMiss",
    "refObsMiss",
    "relPosHeadingValid",
    "relPosNormalized",
]


def as_json(value):
    """Floats as repr strings (exact), everything else as is."""
    return repr(value) if isinstance(value, float) else value


def decode(path):
    """Prints every NAV-RELPOSNED pyubx2 decodes from the file as a JSON line."""
    with open(path, "rb") as stream:
        reader = UBXReader(stream, protfilter=UBX_PROTOCOL, quitonerror=ERR_RAISE)
        for _raw, msg in reader:
            if msg.identity != "NAV-RELPOSNED":
                continue
            fields = {k: as_json(v) for k, v in vars(msg).items() if not k.startswith("_")}
            print(json.dumps(fields))


def scaled(raw, scale):
    """A float that pyubx2's int(value / scale) turns back into exactly `raw`."""
    value = raw * scale
    for _ in range(64):
        got = int(value / scale)
        if got == raw:
            return value
        value = math.nextafter(value, math.inf if got < raw else -math.inf)
    raise AssertionError(f"no float for raw {raw} at scale {scale}")


def pick(rng, lo, hi, limits):
    """Mostly uniform over [lo, hi], sometimes one of the limits (or zero)."""
    if rng.random() < 0.2:
        return rng.choice(limits)
    return rng.randint(lo, hi)


def random_raw(rng, version):
    """Raw wire integers of one NAV-RELPOSNED message."""
    cm = lambda: pick(rng, *I32, [I32[0], I32[1], -1, 0, 1])
    hp = lambda: pick(rng, -99, 99, [-99, 99, -1, 0, 1])
    acc = lambda: pick(rng, *U32, [0, 1, U32[1]])
    raw = {
        "version": version,
        "refStationID": rng.randint(0, 0xFFFF),
        "iTOW": pick(rng, *U32, [0, U32[1]]),
        "relPosN": cm(),
        "relPosE": cm(),
        "relPosD": cm(),
        "relPosHPN": hp(),
        "relPosHPE": hp(),
        "relPosHPD": hp(),
        "accN": acc(),
        "accE": acc(),
        "accD": acc(),
        "flags": rng.getrandbits(10 if version == 1 else 8),
    }
    if version == 1:
        raw.update(
            relPosLength=cm(),
            relPosHPLength=hp(),
            relPosHeading=pick(rng, *I32, [I32[0], I32[1], -18_000_000, 36_000_000]),
            accLength=acc(),
            accHeading=acc(),
        )
    return raw


def relposned_message(raw):
    """The pyubx2 message for the raw values (scaled as pyubx2 wants them)."""
    kwargs = {
        "version": raw["version"],
        "refStationID": raw["refStationID"],
        "iTOW": raw["iTOW"],
    }
    for axis in "NED":
        kwargs[f"relPos{axis}"] = raw[f"relPos{axis}"]
        kwargs[f"_HPrelPos{axis}"] = scaled(raw[f"relPosHP{axis}"], 0.01)
        kwargs[f"acc{axis}"] = scaled(raw[f"acc{axis}"], 0.1)
    if raw["version"] == 1:
        kwargs["relPosLength"] = raw["relPosLength"]
        kwargs["_HPrelPosLength"] = scaled(raw["relPosHPLength"], 0.01)
        kwargs["relPosHeading"] = scaled(raw["relPosHeading"], 1e-5)
        kwargs["accLength"] = scaled(raw["accLength"], 0.1)
        kwargs["accHeading"] = scaled(raw["accHeading"], 1e-5)
    flags = raw["flags"]
    for name, (shift, width) in zip(FLAG_BITS, [(0, 1), (1, 1), (2, 1), (3, 2), (5, 1),
                                                (6, 1), (7, 1), (8, 1), (9, 1)]):
        kwargs[name] = (flags >> shift) & ((1 << width) - 1)
    return UBXMessage("NAV", "NAV-RELPOSNED", GET, **kwargs)


def check_payload(msg, raw):
    """Every raw field of the payload pyubx2 built is the intended one."""
    p = msg.payload
    v1 = raw["version"] == 1
    assert len(p) == (64 if v1 else 40), len(p)
    if v1:
        got = struct.unpack("<BBHIiiiiiIbbbbIIIIII", p[:60])
        names = ["version", "_", "refStationID", "iTOW", "relPosN", "relPosE", "relPosD",
                 "relPosLength", "relPosHeading", "_", "relPosHPN", "relPosHPE", "relPosHPD",
                 "relPosHPLength", "accN", "accE", "accD", "accLength", "accHeading", "_"]
    else:
        got = struct.unpack("<BBHIiiibbbBIII", p[:36])
        names = ["version", "_", "refStationID", "iTOW", "relPosN", "relPosE", "relPosD",
                 "relPosHPN", "relPosHPE", "relPosHPD", "_", "accN", "accE", "accD"]
    flags = struct.unpack("<I", p[60:64] if v1 else p[36:40])[0]
    for name, value in zip(names, got):
        if name == "_":
            assert value == 0, (name, value)
        else:
            assert value == raw[name], (name, value, raw[name])
    assert flags == raw["flags"], (flags, raw["flags"])


def other_ubx(rng):
    """Another NAV message pyubx2 builds (class NAV = 0x01)."""
    itow = rng.randint(*U32)
    kind = rng.choice(["NAV-PVT", "NAV-STATUS", "NAV-POSLLH"])
    if kind == "NAV-PVT":
        return UBXMessage("NAV", kind, GET, iTOW=itow, year=2026, month=12, day=13,
                          fixType=3, numSV=rng.randint(0, 40),
                          lon=rng.uniform(-180, 180), lat=rng.uniform(-90, 90))
    if kind == "NAV-STATUS":
        return UBXMessage("NAV", kind, GET, iTOW=itow, gpsFix=rng.randint(0, 5), gpsFixOk=1)
    return UBXMessage("NAV", kind, GET, iTOW=itow, lon=rng.uniform(-180, 180),
                      lat=rng.uniform(-90, 90), height=rng.randint(-1000, 100000))


def nmea(rng):
    """A GGA or RMC sentence (pynmeagps, pyubx2's NMEA sibling)."""
    lat, lon = rng.uniform(-90, 90), rng.uniform(-180, 180)
    if rng.random() < 0.5:
        return NMEAMessage("GN", "GGA", NMEA_GET, lat=lat, lon=lon, quality=4,
                           numSV=rng.randint(0, 30)).serialize()
    return NMEAMessage("GN", "RMC", NMEA_GET, lat=lat, lon=lon, status="A").serialize()


def generate(seed, count, path):
    """Writes the interleaved stream and prints the expected events."""
    rng = random.Random(seed)
    out = bytearray()
    events = []
    made = 0
    while made < count:
        roll = rng.random()
        if roll < 0.6:
            raw = random_raw(rng, made % 2)
            msg = relposned_message(raw)
            check_payload(msg, raw)
            out += msg.serialize()
            events.append({"kind": "relposned", **raw})
            made += 1
        elif roll < 0.8:
            msg = other_ubx(rng)
            out += msg.serialize()
            events.append({"kind": "ubx", "class": msg.msg_cls[0], "id": msg.msg_id[0]})
        else:
            out += nmea(rng)
            events.append({"kind": "nmea"})
    with open(path, "wb") as f:
        f.write(out)
    for event in events:
        print(json.dumps(event))


def main(argv):
    if len(argv) == 3 and argv[1] == "decode":
        decode(argv[2])
    elif len(argv) == 5 and argv[1] == "generate":
        generate(int(argv[2]), int(argv[3]), argv[4])
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
