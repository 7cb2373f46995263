#!/usr/bin/env bash
# The Fast DDS participant profiles of the two hosts (docs/deployment.md, "Two hosts"): the rig
# computer and the workstation. Fast DDS 2.9 XML has no variable substitution, so the addresses live
# here, as arguments, and this script writes one file per host:
#   OUT/rig.xml          transport (UDP on the rig's address only), the discovery-server profile run
#                        by fast-discovery-server, the client profile, the initial-peers profile
#   OUT/workstation.xml  transport (UDP on the workstation's address only), client, initial peers
# Both files define the same profile names, so launch files and env files name a profile, never an
# address:
#   cdcr_net_ds      CLIENT of the discovery server on the rig (the default, docs/deployment.md)
#   cdcr_net_peers   simple discovery with both addresses as initial peers (no server process)
# The committed deploy/hosts/lab/ is this script's output with the lab's default addresses
# (tests/multihost checks that they are equal: edit the defaults here, then regenerate).
set -euo pipefail

# The lab's default addresses (the rig computer and the workstation on one private subnet).
rig_ip="192.168.50.10"
workstation_ip="192.168.50.20"
server_port=11811            # fast-discovery-server's default port
peers_range=16               # participant ids per host that initial peers reach (see below)
out_dir=""

usage() {
  cat <<EOF
Usage: $(basename "$0") --out DIR [--rig-ip A] [--workstation-ip B] [--server-port P] [--peers-range N]

Writes DIR/rig.xml and DIR/workstation.xml: the Fast DDS profiles of the rig computer and of the
workstation (UDP only, each host on its own address, lease durations of deploy/qos/cdcr_qos.xml).
Load one with --qos-host FILE (env CDCR_QOS_HOST_FILE) after the project's QoS file and pick a
profile with --qos-profile (env CDCR_QOS_PROFILE): cdcr_net_ds (discovery server on the rig) or
cdcr_net_peers (initial peers).

Options:
  --out DIR              output folder (created if absent; the two files are overwritten)
  --rig-ip A             the rig computer's IPv4 address (default ${rig_ip})
  --workstation-ip B     the workstation's IPv4 address (default ${workstation_ip})
  --server-port P        UDP port of the discovery server on the rig (default ${server_port})
  --peers-range N        initial peers reach participant ids 0..N-1 on each host (default ${peers_range};
                         Fast DDS's default, 4, is fewer than the processes of one host)
  -h, --help             this text

Exit codes: 0 written, 2 bad option or value, 1 the files could not be written.
EOF
}

die_usage() {
  echo "make_host_profiles.sh: $*" >&2
  echo "make_host_profiles.sh: see --help" >&2
  exit 2
}

is_ipv4() {
  local ip="$1" part
  [[ "${ip}" =~ ^([0-9]{1,3})\.([0-9]{1,3})\.([0-9]{1,3})\.([0-9]{1,3})$ ]] || return 1
  for part in "${BASH_REMATCH[@]:1}"; do
    ((10#${part} <= 255)) || return 1
  done
  return 0
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) [[ $# -ge 2 ]] || die_usage "--out needs a folder"; out_dir="$2"; shift 2 ;;
    --rig-ip) [[ $# -ge 2 ]] || die_usage "--rig-ip needs an address"; rig_ip="$2"; shift 2 ;;
    --workstation-ip) [[ $# -ge 2 ]] || die_usage "--workstation-ip needs an address"; workstation_ip="$2"; shift 2 ;;
    --server-port) [[ $# -ge 2 ]] || die_usage "--server-port needs a number"; server_port="$2"; shift 2 ;;
    --peers-range) [[ $# -ge 2 ]] || die_usage "--peers-range needs a number"; peers_range="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) die_usage "unknown option '$1'" ;;
  esac
done

[[ -n "${out_dir}" ]] || die_usage "--out DIR is required"
is_ipv4 "${rig_ip}" || die_usage "--rig-ip '${rig_ip}' is not an IPv4 address (e.g. 192.168.50.10)"
is_ipv4 "${workstation_ip}" || die_usage "--workstation-ip '${workstation_ip}' is not an IPv4 address"
[[ "${rig_ip}" != "${workstation_ip}" ]] || die_usage "--rig-ip and --workstation-ip are both '${rig_ip}'"
[[ "${server_port}" =~ ^[0-9]+$ ]] && ((server_port >= 1024 && server_port <= 65535)) ||
  die_usage "--server-port '${server_port}' is not a port in 1024..65535"
# Fast DDS's port mapping (7400 + 250 * domain + 10 + 2 * participant id) leaves room for ~120
# participant ids per domain; 1..100 is more than any host needs.
[[ "${peers_range}" =~ ^[0-9]+$ ]] && ((peers_range >= 1 && peers_range <= 100)) ||
  die_usage "--peers-range '${peers_range}' is not a number in 1..100"

mkdir -p "${out_dir}" || { echo "make_host_profiles.sh: cannot create '${out_dir}'" >&2; exit 1; }

# The discovery server's GUID prefix: the one `fast-discovery-server -i 0` uses, so a server started
# by hand with `-i 0 -l RIG_IP` is interchangeable with the profile below.
readonly server_prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41"

# Lease durations: the same as cdcr_local_udp in deploy/qos/cdcr_qos.xml (1 s, announced every
# 250 ms): a killed process is unmatched within 1 s on either host.
lease_xml() {
  cat <<EOF
            <leaseDuration><sec>1</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
EOF
}

# host_file NAME IP TRANSPORT_ID WITH_SERVER
host_file() {
  local name="$1" ip="$2" transport="$3" with_server="$4"
  cat <<EOF
<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profiles of the ${name} (generated by deploy/hosts/make_host_profiles.sh: edit its
  arguments, not this file):
    rig computer ${rig_ip}, workstation ${workstation_ip}, discovery server ${rig_ip}:${server_port}.
  Loaded after deploy/qos/cdcr_qos.xml (--qos-host / CDCR_QOS_HOST_FILE); pick a profile with
  --qos-profile / CDCR_QOS_PROFILE: cdcr_net_ds (default) or cdcr_net_peers.

  UDP only, on this host's address only (no SHM: the processes of the other host cannot use it, and
  Debian's Fast DDS 2.9.1 has SHM bugs that restarts and SIGKILLs hit, docs/services.md). Processes
  of this host reach each other through the same address (the kernel delivers it locally).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- maxInitialPeersRange ${peers_range}: an initial peer without a port stands for participant ids
           0..$((peers_range - 1)) (Fast DDS's default is 4, fewer than the processes of one host: bridge, plant,
           estimator, controllers, supervisor, recorder, CLI clients). Used by cdcr_net_peers only. -->
      <transport_descriptor>
        <transport_id>${transport}</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>${peers_range}</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>${ip}</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
EOF
  if [[ "${with_server}" == 1 ]]; then
    cat <<EOF

    <!-- The discovery server (deploy/launch/rig.yaml runs it: fast-discovery-server -x
         cdcr_discovery_server@THIS_FILE). It only relays discovery: data flows directly between the
         participants. Fixed prefix and locator: what every client's RemoteServer names. -->
    <participant profile_name="cdcr_discovery_server">
      <rtps>
        <prefix>${server_prefix}</prefix>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>${transport}</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
$(lease_xml)
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>${rig_ip}</address><port>${server_port}</port></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>
EOF
  fi
  cat <<EOF

    <!-- Every process of this host, discovery through the server on the rig computer: no multicast
         needed on the lab network, and no participant-id range to cover. -->
    <participant profile_name="cdcr_net_ds">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>${transport}</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="${server_prefix}">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>${rig_ip}</address><port>${server_port}</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
$(lease_xml)
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- The alternative without a server process: simple discovery, announced to both hosts'
         addresses (participant ids 0..$((peers_range - 1)) on each, maxInitialPeersRange above). -->
    <participant profile_name="cdcr_net_peers">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>${transport}</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
$(lease_xml)
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>${rig_ip}</address></udpv4></locator>
            <locator><udpv4><address>${workstation_ip}</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
EOF
}

write() {
  local file="$1"
  shift
  if ! host_file "$@" > "${file}.tmp"; then
    echo "make_host_profiles.sh: cannot write '${file}'" >&2
    exit 1
  fi
  mv "${file}.tmp" "${file}"
  echo "make_host_profiles.sh: wrote ${file}"
}

write "${out_dir}/rig.xml" "rig computer" "${rig_ip}" cdcr_udp_rig 1
write "${out_dir}/workstation.xml" "workstation" "${workstation_ip}" cdcr_udp_workstation 0
