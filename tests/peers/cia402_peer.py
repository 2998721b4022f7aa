#!/usr/bin/env python3
"""An independent CANopen CiA 402 drive for the interop test (tests/interop_canopen.rs).

python-can (interface='slcan' on a pseudo-terminal) + canopen's LocalNode: canopen provides the
SDO server (aborts 0x06020000 for objects not in the dictionary), the NMT slave and the heartbeat
producer (started when the master writes 0x1017). Written here, independently of the Rust code:
the object dictionary, a small CiA 402 power state machine driven by controlword writes (SDO or
RPDO), RPDO reception and TPDO transmission on SYNC, both decoded from the mapping objects
(0x1400/0x1600, 0x1800/0x1A00) the master wrote.

Objects for segmented SDO (canopen's SdoServer answers values over 4 bytes segmented, size
indicated): 0x1008 device name, 0x1009 hardware and 0x100A software version (VISIBLE_STRING,
read-only: canopen accepts the initiate of a segmented write to them and aborts 0x06010002 only
at the last segment), 0x1018 identity (sub-indices 1..3; sub 4 is absent → 0x06090011) and
0x2100, a writable DOMAIN (initially empty: a read aborts 0x08000024).

An NMT reset node (0x81) or reset communication (0x82) reboots the peer like a drive: the object
dictionary (all of it, or 0x1000..0x1FFF) returns to its defaults, the power state to switch on
disabled, RPDOs are forgotten, and a boot-up message (0x700 + node, [0x00]) is sent before the
node enters pre-operational. canopen's NmtSlave alone would only set its state to INITIALISING
and keep sending heartbeats with 0x00 in them, and never send a boot-up for a command received
over the bus; the default 0x1017 is 0, so after a reboot the peer is silent until configured.

Usage: cia402_peer.py --channel /dev/pts/N [--node 5] [--supported 0x0D] [--report FILE]
Prints READY on stdout once connected. Commands on stdin, one per line:
  stop_heartbeat   stop the heartbeat producer (the master must declare the drive lost)
  fault            enter Fault and send an EMCY 0x2310 (the master must reset it)
  reboot           reboot as on NMT reset node (boot-up message)
  quit             write the JSON report and exit (also on EOF or SIGTERM)
"""

import argparse
import json
import signal
import struct
import sys
import threading
import time

import canopen
from canopen import objectdictionary as od
from canopen.objectdictionary import ODArray, ODRecord, ODVariable
from canopen.sdo import SdoAbortedError

STATUSWORD = {
    "not_ready_to_switch_on": 0x0000,
    "switch_on_disabled": 0x0240,
    "ready_to_switch_on": 0x0231,
    "switched_on": 0x0233,
    "operation_enabled": 0x0237,
    "quick_stop_active": 0x0217,
    "fault_reaction_active": 0x021F,
    "fault": 0x0218,
}
MODE_BITS = {1: 0, 3: 2, 4: 3, 8: 7}  # 0x6060 value -> 0x6502 bit
DEVICE_NAME = "SM23165MT CiA 402 peer (python-canopen)"
HARDWARE_VERSION = "rev B"
SOFTWARE_VERSION = "cia402_peer.py / canopen 2.4.1"
IDENTITY = {1: 0x000002A5, 2: 0x00023165, 3: 0x00010002}


def var(index, sub, name, dtype, access="rw", default=0):
    v = ODVariable(name, index, sub)
    v.data_type = dtype
    v.access_type = access
    v.default = default
    return v


def build_od(supported):
    d = od.ObjectDictionary()
    for index, name, dtype, access, default in [
        (0x1000, "device_type", od.UNSIGNED32, "ro", 0x00020192),
        (0x1001, "error_register", od.UNSIGNED8, "ro", 0),
        (0x1017, "producer_heartbeat_time", od.UNSIGNED16, "rw", 0),
        (0x603F, "error_code", od.UNSIGNED16, "ro", 0),
        (0x6040, "controlword", od.UNSIGNED16, "rw", 0),
        (0x6041, "statusword", od.UNSIGNED16, "ro", 0),
        (0x6060, "modes_of_operation", od.INTEGER8, "rw", 0),
        (0x6061, "modes_of_operation_display", od.INTEGER8, "ro", 0),
        (0x6064, "position_actual_value", od.INTEGER32, "ro", 1234),
        (0x606C, "velocity_actual_value", od.INTEGER32, "ro", -50),
        (0x6071, "target_torque", od.INTEGER16, "rw", 0),
        (0x6077, "torque_actual_value", od.INTEGER16, "ro", 10),
        (0x6078, "current_actual_value", od.INTEGER16, "ro", 20),
        (0x607A, "target_position", od.INTEGER32, "rw", 0),
        (0x60FF, "target_velocity", od.INTEGER32, "rw", 0),
        (0x6502, "supported_drive_modes", od.UNSIGNED32, "ro", supported),
    ]:
        d.add_object(var(index, 0, name, dtype, access, default))
    for index, name, text in [
        (0x1008, "manufacturer_device_name", DEVICE_NAME),
        (0x1009, "manufacturer_hardware_version", HARDWARE_VERSION),
        (0x100A, "manufacturer_software_version", SOFTWARE_VERSION),
    ]:
        d.add_object(var(index, 0, name, od.VISIBLE_STRING, "ro", text))
    d.add_object(var(0x2100, 0, "scratch_domain", od.DOMAIN, "rw", b""))
    ident = ODRecord("identity", 0x1018)
    ident.add_member(var(0x1018, 0, "highest_subindex", od.UNSIGNED8, "ro", 3))
    for sub, name in [(1, "vendor_id"), (2, "product_code"), (3, "revision_number")]:
        ident.add_member(var(0x1018, sub, name, od.UNSIGNED32, "ro", IDENTITY[sub]))
    d.add_object(ident)
    for n in range(4):
        for comm, kind, cob in [(0x1400 + n, "rpdo", 0x200 + 0x100 * n), (0x1800 + n, "tpdo", 0x180 + 0x100 * n)]:
            r = ODRecord(f"{kind}{n + 1}_communication", comm)
            r.add_member(var(comm, 0, "highest_subindex", od.UNSIGNED8, "ro", 5 if kind == "tpdo" else 2))
            r.add_member(var(comm, 1, "cob_id", od.UNSIGNED32, "rw", 0x80000000 | cob))
            r.add_member(var(comm, 2, "transmission_type", od.UNSIGNED8, "rw", 255))
            if kind == "tpdo":
                r.add_member(var(comm, 3, "inhibit_time", od.UNSIGNED16, "rw", 0))
                r.add_member(var(comm, 5, "event_timer", od.UNSIGNED16, "rw", 0))
            d.add_object(r)
        for mapping, kind in [(0x1600 + n, "rpdo"), (0x1A00 + n, "tpdo")]:
            a = ODArray(f"{kind}{n + 1}_mapping", mapping)
            a.add_member(var(mapping, 0, "number_of_entries", od.UNSIGNED8, "rw", 0))
            for s in range(1, 9):
                a.add_member(var(mapping, s, f"entry_{s}", od.UNSIGNED32, "rw", 0))
            d.add_object(a)
    return d


class Peer:
    def __init__(self, args):
        self.lock = threading.Lock()
        self.supported = args.supported
        self.state = "switch_on_disabled"
        self.prev_cw = 0
        self.report = {
            "node": args.node,
            "nmt_commands": [],
            "cia402_states": [self.state],
            "controlwords": [],
            "sdo_writes": [],
            "rpdo_values": {},
            "syncs": 0,
            "tpdos_sent": 0,
            "heartbeat_stopped": False,
            "domain_writes": [],
            "reboots": [],
            "errors": [],
        }
        self.rpdo_subscribed = set()
        self.in_rpdo = False
        self.network = canopen.Network()
        self.network.connect(interface="slcan", channel=args.channel, bitrate=500000, sleep_after_open=0.05)
        self.node = canopen.LocalNode(args.node, build_od(args.supported))
        self.node.add_read_callback(self.on_read)
        self.node.add_write_callback(self.on_write)
        self.network.add_node(self.node)
        self.network.subscribe(0x000, self.on_nmt)
        self.network.subscribe(0x080, self.on_sync)
        self.node.nmt.send_command(0x81)  # reset: boot-up message
        self.node.nmt.send_command(0x80)  # pre-operational

    # --- object dictionary hooks -------------------------------------------------------------
    def on_read(self, index, subindex, od):
        if index == 0x6041:
            return STATUSWORD[self.state]
        return None

    def on_write(self, index, subindex, od, data):
        value = int.from_bytes(data, "little", signed=False)
        if od.data_type in (canopen.objectdictionary.DOMAIN, canopen.objectdictionary.VISIBLE_STRING):
            self.report["domain_writes"].append([index, subindex, bytes(data).hex()])
            return
        if not self.in_rpdo:
            self.report["sdo_writes"].append([index, subindex, value])
        if index == 0x6060:
            mode = struct.unpack("<b", data[:1])[0]
            bit = MODE_BITS.get(mode)
            if bit is None or not (self.supported >> bit) & 1:
                raise SdoAbortedError(0x06090030)
            self.node.data_store.setdefault(0x6061, {})[0] = bytes(data)
        if index == 0x6040:
            self.on_controlword(value)

    # --- CiA 402 --------------------------------------------------------------------------
    def set_state(self, new):
        if new != self.state:
            self.state = new
            self.report["cia402_states"].append(new)

    def on_controlword(self, cw):
        with self.lock:
            if not self.report["controlwords"] or self.report["controlwords"][-1] != cw:
                self.report["controlwords"].append(cw)
            prev, self.prev_cw = self.prev_cw, cw
            s = self.state
            if s in ("fault", "fault_reaction_active"):
                if s == "fault" and cw & 0x80 and not prev & 0x80:
                    self.set_state("switch_on_disabled")
                return
            if not cw & 0x02:  # disable voltage
                self.set_state("switch_on_disabled")
            elif not cw & 0x04:  # quick stop
                self.set_state("quick_stop_active" if s == "operation_enabled" else "switch_on_disabled")
            elif cw & 0x0F == 0x06:  # shutdown
                if s in ("switch_on_disabled", "switched_on", "operation_enabled"):
                    self.set_state("ready_to_switch_on")
            elif cw & 0x0F == 0x07:  # switch on / disable operation
                if s in ("ready_to_switch_on", "operation_enabled"):
                    self.set_state("switched_on")
            elif cw & 0x0F == 0x0F:  # enable operation
                if s in ("switched_on", "quick_stop_active"):
                    self.set_state("operation_enabled")
                elif s == "ready_to_switch_on":
                    self.set_state("switched_on")

    def fault(self):
        with self.lock:
            self.set_state("fault")
        self.node.data_store.setdefault(0x603F, {})[0] = struct.pack("<H", 0x2310)
        self.node.emcy.send(0x2310, 0x01)

    # --- NMT, PDOs ------------------------------------------------------------------------
    def on_nmt(self, can_id, data, timestamp):
        if len(data) == 2 and data[1] in (0, self.node.id):
            self.report["nmt_commands"].append(data[0])
            if data[0] == 0x01:
                self.subscribe_rpdos()
            elif data[0] in (0x81, 0x82):
                self.reboot(data[0])

    def reboot(self, command):
        """Reset node (0x81) or communication (0x82), then boot-up and pre-operational."""
        with self.lock:
            if command == 0x81:
                self.node.data_store.clear()
                self.set_state("switch_on_disabled")
                self.prev_cw = 0
            else:
                for index in [i for i in self.node.data_store if 0x1000 <= i <= 0x1FFF]:
                    del self.node.data_store[index]
            for cob in self.rpdo_subscribed:
                self.network.unsubscribe(cob)
            self.rpdo_subscribed.clear()
            self.report["reboots"].append(command)
        self.node.nmt.send_command(0x81)  # INITIALISING: sends the boot-up message
        self.node.nmt.send_command(0x80)  # pre-operational, heartbeat from the default 0x1017

    def raw(self, index, sub):
        try:
            return self.node.data_store[index][sub]
        except KeyError:
            return self.node.get_data(index, sub)

    def u32(self, index, sub):
        return int.from_bytes(self.raw(index, sub), "little")

    def mapping(self, index):
        entries = []
        for s in range(1, self.u32(index, 0) + 1):
            rec = self.u32(index, s)
            entries.append((rec >> 16, (rec >> 8) & 0xFF, rec & 0xFF))
        return entries

    def subscribe_rpdos(self):
        for n in range(4):
            cob = self.u32(0x1400 + n, 1)
            if cob & 0x80000000 or (cob & 0x7FF) in self.rpdo_subscribed:
                continue
            entries = self.mapping(0x1600 + n)
            self.rpdo_subscribed.add(cob & 0x7FF)
            self.network.subscribe(cob & 0x7FF, lambda c, d, t, e=entries: self.on_rpdo(e, d))

    def on_rpdo(self, entries, data):
        if self.node.nmt.state != "OPERATIONAL":
            return
        at = 0
        for index, sub, bits in entries:
            n = bits // 8
            chunk = bytes(data[at:at + n])
            at += n
            if len(chunk) != n:
                self.report["errors"].append(f"short RPDO for 0x{index:04X}")
                return
            values = self.report["rpdo_values"].setdefault(f"0x{index:04X}", [])
            signed = int.from_bytes(chunk, "little", signed=True)
            if not values or values[-1] != signed:
                values.append(signed)
            self.in_rpdo = True
            try:
                self.node.set_data(index, sub, chunk)
            finally:
                self.in_rpdo = False

    def on_sync(self, can_id, data, timestamp):
        self.report["syncs"] += 1
        if self.node.nmt.state != "OPERATIONAL":
            return
        for n in range(4):
            cob = self.u32(0x1800 + n, 1)
            ttype = self.u32(0x1800 + n, 2)
            if cob & 0x80000000 or not 1 <= ttype <= 240:
                continue
            payload = b""
            for index, sub, bits in self.mapping(0x1A00 + n):
                if index == 0x6041:
                    payload += struct.pack("<H", STATUSWORD[self.state])
                else:
                    payload += bytes(self.node.get_data(index, sub))[: bits // 8]
            self.network.send_message(cob & 0x7FF, payload)
            self.report["tpdos_sent"] += 1

    def close(self, path):
        self.report["final_nmt_state"] = self.node.nmt.state
        self.report["final_sdo_values"] = {
            f"0x{i:04X}": int.from_bytes(self.raw(i, 0), "little", signed=True)
            for i in (0x1017, 0x6060, 0x60FF, 0x6071, 0x607A)
        }
        text = json.dumps(self.report, indent=1)
        if path:
            with open(path, "w") as f:
                f.write(text)
        else:
            print(text, flush=True)
        try:
            self.node.nmt.stop_heartbeat()
            self.network.disconnect()
        except Exception:  # noqa: BLE001 - best effort at exit
            pass


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--channel", required=True)
    p.add_argument("--node", type=int, default=5)
    p.add_argument("--supported", type=lambda s: int(s, 0), default=0x0D)
    p.add_argument("--report")
    args = p.parse_args()
    peer = Peer(args)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())

    def commands():
        for line in sys.stdin:
            cmd = line.strip()
            if cmd == "stop_heartbeat":
                peer.node.nmt.stop_heartbeat()
                peer.report["heartbeat_stopped"] = True
            elif cmd == "fault":
                peer.fault()
            elif cmd == "reboot":
                peer.reboot(0x81)
            elif cmd == "quit":
                break
            print(f"OK {cmd}", flush=True)
        done.set()

    threading.Thread(target=commands, daemon=True).start()
    print("READY", flush=True)
    deadline = time.monotonic() + 120
    while not done.wait(0.1) and time.monotonic() < deadline:
        pass
    peer.close(args.report)


if __name__ == "__main__":
    main()
