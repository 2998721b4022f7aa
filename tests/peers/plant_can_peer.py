"""An independent SLCAN host against `rig plant`'s CAN pseudo-terminal (tests/plant_process.rs).

python-can's `slcan` interface opens the port (it sends its own C / S6 / O), canopen's
`RemoteNode` (an SDO client, no object dictionary of ours) reads 0x1000 of node 1, and the
heartbeats of nodes 1..4 are collected from the raw bus. Prints one `key value` line per result:

    heartbeat <node> <state byte>
    device_type <hex>
    done

Usage: python3 plant_can_peer.py PORT
"""

import sys
import time

import can
import canopen


def main(port: str) -> None:
    net = canopen.Network()
    net.connect(interface="slcan", channel=port, bitrate=500000)
    heartbeats = {}

    def on_heartbeat(can_id, data, _timestamp):
        if data:
            heartbeats.setdefault(can_id - 0x700, data[0])

    for node_id in (1, 2, 3, 4):
        net.subscribe(0x700 + node_id, on_heartbeat)
    node = canopen.RemoteNode(1, canopen.ObjectDictionary())
    net.add_node(node)
    deadline = time.time() + 3.0
    while len(heartbeats) < 4 and time.time() < deadline:
        time.sleep(0.01)
    for node_id, state in sorted(heartbeats.items()):
        print(f"heartbeat {node_id} {state}", flush=True)
    value = node.sdo.upload(0x1000, 0)
    print(f"device_type {int.from_bytes(value, 'little'):08x}", flush=True)
    net.disconnect()
    print("done", flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
