#!/usr/bin/python3
"""Writes a run's DDS profiles file for stacks spread over several hosts (deploy/launch.sh --hosts).

    hosts_profiles.py BASE_XML OUT_XML NAME=IPV4 [NAME=IPV4 ...]

OUT_XML is BASE_XML (deploy/dds/mpog_qos.xml: every topic profile, unchanged) plus, per host NAME,
a participant profile "host_NAME" derived from BASE_XML's "loopback" profile (its discovery timing
kept): UDPv4 only on that host's address (an interface whitelist; no shared memory, no builtin
transports), multicast off (one metatraffic unicast locator on the host's address, port 0: Fast
DDS's well-known port of the participant id), and every host's address as an initial peer (port
0: the well-known ports of participant ids 0 .. maxInitialPeersRange - 1). Fast DDS XML cannot take
peers from the environment, hence a file per run. A process on host NAME selects its profile with
MPOG_DDS_PROFILES_FILE=OUT_XML MPOG_DDS_PARTICIPANT_PROFILE=host_NAME. Exit 2 on bad arguments.
"""
import ipaddress
import re
import sys
import xml.etree.ElementTree as ET

NS = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"
BASE_PROFILE = "loopback"
# Participants probed per peer address: a host runs at most 3 (a car's farm, planner, tracker; the
# plant's host the plant and the monitor), and one more for a tool such as `mpog-monitor echo`
# there, or a restarted service whose predecessor's port is not yet free.
MAX_INITIAL_PEERS_RANGE = 8


def q(tag):
    return f"{{{NS}}}{tag}"


def sub(parent, tag, text=None):
    e = ET.SubElement(parent, q(tag))
    if text is not None:
        e.text = text
    return e


def udp_locator(parent, address):
    loc = sub(parent, "locator")
    sub(sub(loc, "udpv4"), "address", address)


def main(argv):
    if len(argv) < 4:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    base, out, specs = argv[1], argv[2], argv[3:]
    hosts = []
    for spec in specs:
        m = re.fullmatch(r"([A-Za-z0-9_]+)=(.+)", spec)
        if not m:
            print(f"hosts_profiles.py: '{spec}' is not NAME=IPV4", file=sys.stderr)
            return 2
        try:
            addr = ipaddress.IPv4Address(m.group(2))
        except ValueError:
            print(f"hosts_profiles.py: '{m.group(2)}' (host {m.group(1)}) is not an IPv4 address",
                  file=sys.stderr)
            return 2
        if addr.is_multicast or addr.is_unspecified or addr.is_loopback:
            print(f"hosts_profiles.py: {addr} (host {m.group(1)}) is not a host's unicast address",
                  file=sys.stderr)
            return 2
        hosts.append((m.group(1), str(addr)))
    ET.register_namespace("", NS)
    tree = ET.parse(base)
    profiles = tree.getroot().find(q("profiles"))
    template = profiles.find(f"{q('participant')}[@profile_name='{BASE_PROFILE}']")
    transports = profiles.find(q("transport_descriptors"))
    if template is None or transports is None:
        print(f"hosts_profiles.py: {base} has no '{BASE_PROFILE}' participant profile or no "
              "transport_descriptors", file=sys.stderr)
        return 2
    for name, addr in hosts:
        td = sub(transports, "transport_descriptor")
        sub(td, "transport_id", f"mpog_udp_host_{name}")
        sub(td, "type", "UDPv4")
        sub(td, "maxInitialPeersRange", str(MAX_INITIAL_PEERS_RANGE))
        sub(sub(td, "interfaceWhiteList"), "address", addr)

        p = ET.fromstring(ET.tostring(template))  # a deep copy
        p.set("profile_name", f"host_{name}")
        p.attrib.pop("is_default_profile", None)
        rtps = p.find(q("rtps"))
        rtps.find(q("name")).text = f"mpog_{name}"
        user = rtps.find(q("userTransports"))
        for t in list(user):
            user.remove(t)
        sub(user, "transport_id", f"mpog_udp_host_{name}")
        builtin = rtps.find(q("builtin"))
        udp_locator(sub(builtin, "metatrafficUnicastLocatorList"), addr)
        peers = sub(builtin, "initialPeersList")
        for _, peer in hosts:
            udp_locator(peers, peer)
        profiles.append(p)
    ET.indent(tree)
    tree.write(out, encoding="UTF-8", xml_declaration=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
