#!/usr/bin/env bash
# The DDS Security material of the CDCR services (docs/security.md), with openssl only:
#   - an identity CA (signs the participants' certificates) and a permissions CA (signs the
#     governance and every permissions document),
#   - one identity per service: key.pem, cert.pem (signed by the identity CA), permissions.p7s,
#   - governance.p7s: no unauthenticated participant, join access control, protected discovery and
#     liveliness, every topic under access control, every RTPS message encrypted (AES-GCM),
#   - crl.pem: the identity CA's revocation list (empty unless --revoke).
# The layout is the one cdcr::dds::Participant reads (services/participant.hpp):
#   DIR/identity_ca.pem DIR/permissions_ca.pem DIR/governance.p7s DIR/crl.pem
#   DIR/NAME/cert.pem DIR/NAME/key.pem DIR/NAME/permissions.p7s
# The CA keys stay in DIR/ca/: never copy that folder to a host.
set -euo pipefail

script_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source_dir="$(cd "${script_dir}/../.." && pwd)"
readonly script_dir source_dir

out_dir="${source_dir}/build/pki"
days=365
domain_min=0
domain_max=232          # cdcr::dds::kMaxDomainId
controllers="fnitsmc-a,ann-b"
force=0
expired=()
revoke=()

usage() {
  cat <<EOF
Usage: $(basename "$0") [options]

Makes the CAs, one identity per CDCR service, and the signed governance and permissions documents
of DDS Security (docs/security.md). Needs openssl only.

Options:
  --out DIR             output folder (default: ${out_dir}); must be empty or absent unless --force
  --days N              validity of the CA and identity certificates and of the permissions (default ${days})
  --domain-range A-B    DDS domain ids the governance and the permissions cover (default ${domain_min}-${domain_max});
                        a single id N is N-N
  --controllers LIST    comma-separated controller names (cdcr-controller --id NAME), one identity
                        "controller-NAME" each (default ${controllers})
  --expired NAME        issue identity NAME with a certificate that expired already (repeatable);
                        a controller-X name not in --controllers is added to them
  --revoke NAME         revoke identity NAME in crl.pem (repeatable). On a folder this script made
                        before (DIR/ca exists) and with no other option but --out: revoke only,
                        nothing else is reissued
  --force               remove DIR first if it is not empty
  -h, --help            this text

Identities: plant, motor_bridge, imu_estimator, imu_driver (the MTi on the rig), supervisor, recorder, operator (the cdcr-supervisor
client commands), controller-NAME per controller. Start a service with
  --security DIR --identity NAME   (or CDCR_SECURITY_DIR=DIR CDCR_IDENTITY=NAME)

Exit codes: 0 done, 2 bad option, 1 an openssl step failed.
EOF
}

die_usage() {
  echo "make_pki.sh: $*" >&2
  echo "make_pki.sh: see --help" >&2
  exit 2
}
die() {
  echo "make_pki.sh: $*" >&2
  exit 1
}

only_revoke=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) [[ $# -ge 2 ]] || die_usage "--out needs a folder"; out_dir="$2"; shift 2 ;;
    --days) [[ $# -ge 2 ]] || die_usage "--days needs a number"; days="$2"; only_revoke=0; shift 2 ;;
    --domain-range)
      [[ $# -ge 2 ]] || die_usage "--domain-range needs A-B"
      if [[ "$2" =~ ^([0-9]+)-([0-9]+)$ ]]; then
        domain_min="${BASH_REMATCH[1]}"; domain_max="${BASH_REMATCH[2]}"
      elif [[ "$2" =~ ^[0-9]+$ ]]; then
        domain_min="$2"; domain_max="$2"
      else
        die_usage "--domain-range '$2' is not A-B (e.g. 70-79) nor a single id"
      fi
      only_revoke=0; shift 2 ;;
    --controllers) [[ $# -ge 2 ]] || die_usage "--controllers needs a list"; controllers="$2"; only_revoke=0; shift 2 ;;
    --expired) [[ $# -ge 2 ]] || die_usage "--expired needs an identity name"; expired+=("$2"); only_revoke=0; shift 2 ;;
    --revoke) [[ $# -ge 2 ]] || die_usage "--revoke needs an identity name"; revoke+=("$2"); shift 2 ;;
    --force) force=1; only_revoke=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die_usage "unknown option '$1'" ;;
  esac
done

[[ "${days}" =~ ^[1-9][0-9]*$ ]] || die_usage "--days '${days}' is not a positive whole number"
(( domain_min <= domain_max )) || die_usage "--domain-range ${domain_min}-${domain_max}: the first id is above the second"
(( domain_max <= 232 )) || die_usage "--domain-range ${domain_min}-${domain_max}: ids above 232 do not fit Fast DDS's port mapping"
command -v openssl > /dev/null || die "openssl is not installed (Debian: apt-get install openssl)"

# ---- identities and what each may publish and subscribe (services/topics.hpp, docs/services.md) ---

controller_names=()
IFS=',' read -r -a controller_names <<< "${controllers}"
for c in "${controller_names[@]}"; do
  [[ "${c}" =~ ^[A-Za-z0-9_.-]+$ ]] || die_usage "--controllers: '${c}' is not a valid controller name"
done
add_controller_if_needed() {
  local name="$1"
  if [[ "${name}" == controller-* ]]; then
    local c="${name#controller-}"
    [[ "${c}" =~ ^[A-Za-z0-9_.-]+$ ]] || die_usage "'${name}' is not a valid controller identity"
    for existing in "${controller_names[@]}"; do [[ "${existing}" == "${c}" ]] && return 0; done
    controller_names+=("${c}")
  fi
}
for name in "${expired[@]+"${expired[@]}"}"; do add_controller_if_needed "${name}"; done
if (( only_revoke == 0 )); then
  for name in "${revoke[@]+"${revoke[@]}"}"; do add_controller_if_needed "${name}"; done
fi

identities=(plant motor_bridge imu_estimator imu_driver supervisor recorder operator)
for c in "${controller_names[@]}"; do identities+=("controller-${c}"); done

is_identity() {
  local name="$1"
  for i in "${identities[@]}"; do [[ "${i}" == "${name}" ]] && return 0; done
  return 1
}

# Topics each role publishes / subscribes. The recorder (and any observer) reads every topic and
# writes none. Only controllers write cdcr/cable_cmd, each in its own partition (below); only the
# supervisor writes cdcr/active_controller, cdcr/reference, cdcr/system_status and
# cdcr/supervisor_reply; only the operator writes cdcr/supervisor_request.
publish_topics() {
  case "$1" in
    plant) echo "rig/imu_raw rig/motor_raw sim/ground_truth sim/clock" ;;
    # rig/motor_raw: on the rig the bridge's hardware backend numbers the cycles (docs/hardware.md).
    motor_bridge) echo "rig/motor_raw rig/motor_torque_cmd cdcr/motor_state sim/step_ack" ;;
    imu_estimator) echo "cdcr/tip_state sim/step_ack" ;;
    imu_driver) echo "rig/imu_raw" ;;
    supervisor) echo "cdcr/reference cdcr/active_controller cdcr/system_status cdcr/supervisor_reply sim/step_ack" ;;
    recorder) echo "" ;;
    operator) echo "cdcr/supervisor_request" ;;
    controller-*) echo "cdcr/controller_status sim/step_ack" ;;
    *) die "no role for identity '$1'" ;;
  esac
}
subscribe_topics() {
  case "$1" in
    plant) echo "rig/motor_torque_cmd sim/step_ack" ;;
    motor_bridge) echo "rig/motor_raw cdcr/active_controller" ;;
    imu_estimator) echo "rig/imu_raw rig/motor_raw sim/ground_truth" ;;
    imu_driver) echo "rig/motor_raw" ;;
    supervisor) echo "rig/motor_raw cdcr/motor_state cdcr/tip_state cdcr/controller_status cdcr/supervisor_request sim/ground_truth" ;;
    recorder) echo "rig/* cdcr/* sim/*" ;;
    operator) echo "cdcr/supervisor_reply cdcr/system_status cdcr/controller_status" ;;
    controller-*) echo "cdcr/tip_state cdcr/reference cdcr/motor_state cdcr/active_controller" ;;
    *) die "no role for identity '$1'" ;;
  esac
}

# cdcr/cable_cmd and cdcr/record_batch travel in one DDS partition a source, the name of its
# identity ("controller-<name>", "plant", "motor_bridge", ...; services/controller_names.hpp), and
# each identity may write them in its own partition alone: the bridge, the recorder and the
# supervisor take a sample only under the id its writer's partition names, so a key cannot speak
# for another source. Their readers read "controller-*" and "*".
# One "topic partition" line per partitioned writer (reader) of the identity; empty: none.
publish_partitioned() {
  case "$1" in
    controller-*) printf 'cdcr/cable_cmd %s\ncdcr/record_batch %s\n' "$1" "$1" ;;
    plant | motor_bridge | imu_estimator | supervisor) printf 'cdcr/record_batch %s\n' "$1" ;;
    *) echo "" ;;
  esac
}
subscribe_partitioned() {
  case "$1" in
    motor_bridge) echo "cdcr/cable_cmd controller-*" ;;
    supervisor | recorder) printf 'cdcr/cable_cmd controller-*\ncdcr/record_batch *\n' ;;
    *) echo "" ;;
  esac
}

# One <publish> or <subscribe> criterion ($1) of topic $2 in partition $3.
partitioned_xml() {
  printf '        <%s>\n          <topics>\n            <topic>%s</topic>\n          </topics>\n' "$1" "$2"
  printf '          <partitions>\n            <partition>%s</partition>\n          </partitions>\n        </%s>\n' "$3" "$1"
}
# Every "topic partition" line of $2 as a criterion $1.
partitioned_xml_lines() {
  local kind="$1" line
  while IFS= read -r line; do
    [[ -n "${line}" ]] && partitioned_xml "${kind}" "${line%% *}" "${line#* }"
  done <<< "$2"
  return 0
}

# ---- openssl helpers ------------------------------------------------------------------------------

ca_dir="${out_dir}/ca"

# Runs openssl quietly; on failure prints its output and the step, and exits 1.
run_openssl() {
  local step="$1"
  shift
  local log
  if ! log="$(openssl "$@" 2>&1)"; then
    echo "${log}" >&2
    die "openssl failed: ${step}"
  fi
}

# One `openssl ca` configuration per CA: its database lets us issue with dates in the past
# (--expired) and revoke (--revoke) without any other tool.
write_ca_config() {
  local name="$1" dir="${ca_dir}/$1"
  mkdir -p "${dir}/newcerts"
  : > "${dir}/index.txt"
  echo "unique_subject = no" > "${dir}/index.txt.attr"
  echo 1000 > "${dir}/serial"
  echo 1000 > "${dir}/crlnumber"
  cat > "${dir}/openssl.cnf" <<EOF
[ ca ]
default_ca = cdcr_ca

[ cdcr_ca ]
dir = ${dir}
database = \$dir/index.txt
new_certs_dir = \$dir/newcerts
serial = \$dir/serial
crlnumber = \$dir/crlnumber
certificate = \$dir/cert.pem
private_key = \$dir/key.pem
default_md = sha256
default_crl_days = ${days}
policy = cdcr_policy
unique_subject = no
email_in_dn = no
copy_extensions = none
x509_extensions = identity_ext

[ cdcr_policy ]
organizationName = supplied
commonName = supplied

[ req ]
distinguished_name = req_dn
prompt = no
[ req_dn ]
O = cdcr
CN = cdcr ${name}

[ ca_ext ]
basicConstraints = critical, CA:TRUE
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash

[ identity_ext ]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature, keyAgreement
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
EOF
}

# An EC P-256 key: Fast DDS's builtin plugins sign with ECDSA-SHA256 (PKI-DH handshake) and check
# that the CAs use it.
make_key() {
  run_openssl "key $1" genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1"
  chmod 600 "$1"
}

make_ca() {
  local name="$1" dir="${ca_dir}/$1"
  write_ca_config "${name}"
  make_key "${dir}/key.pem"
  run_openssl "self-signed ${name}" req -x509 -new -config "${dir}/openssl.cnf" -extensions ca_ext \
    -key "${dir}/key.pem" -sha256 -days "${days}" -out "${dir}/cert.pem"
}

# identity NAME [expired]: key, CSR, certificate signed by the identity CA.
make_identity_cert() {
  local name="$1" expired_cert="$2" dir="${out_dir}/$1"
  mkdir -p "${dir}"
  make_key "${dir}/key.pem"
  run_openssl "request ${name}" req -new -key "${dir}/key.pem" -subj "/O=cdcr/CN=${name}" -out "${dir}/request.csr"
  local dates=(-days "${days}")
  if [[ "${expired_cert}" == 1 ]]; then
    # Valid for one day, two days ago: refused by every peer, with no clock tricks.
    dates=(-startdate "$(date -u -d '-2 days' +%Y%m%d%H%M%SZ)" -enddate "$(date -u -d '-1 day' +%Y%m%d%H%M%SZ)")
  fi
  run_openssl "certificate ${name}" ca -batch -notext -config "${ca_dir}/identity_ca/openssl.cnf" \
    "${dates[@]}" -in "${dir}/request.csr" -out "${dir}/cert.pem"
  rm -f "${dir}/request.csr"
}

# The subject as the permissions document names it (RFC 2253 order, most specific first), from
# the certificate itself so that it always matches what the peers see.
subject_of() {
  openssl x509 -in "$1" -noout -subject -nameopt RFC2253 | sed 's/^subject=//'
}

# openssl smime -text: Fast DDS verifies the S/MIME signature with PKCS7_TEXT (text/plain part).
sign_document() {
  run_openssl "sign $1" smime -sign -text -in "$1" -out "$2" \
    -signer "${ca_dir}/permissions_ca/cert.pem" -inkey "${ca_dir}/permissions_ca/key.pem"
}

topic_list_xml() {
  local t
  for t in $1; do printf '              <topic>%s</topic>\n' "${t}"; done
}

write_permissions() {
  local name="$1" dir="${out_dir}/$1"
  local subject not_before not_after pub sub
  subject="$(subject_of "${dir}/cert.pem")"
  not_before="$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 hour')"
  not_after="$(date -u +%Y-%m-%dT%H:%M:%S -d "+${days} days")"
  pub="$(publish_topics "${name}")"
  sub="$(subscribe_topics "${name}")"
  local pub_part sub_part
  pub_part="$(publish_partitioned "${name}")"
  sub_part="$(subscribe_partitioned "${name}")"
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Permissions of identity '${name}' (made by deploy/security/make_pki.sh). Anything not allowed
     here is denied. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="cdcr_${name}">
      <subject_name>${subject}</subject_name>
      <validity>
        <not_before>${not_before}</not_before>
        <not_after>${not_after}</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range><min>${domain_min}</min><max>${domain_max}</max></id_range>
        </domains>
EOF
    if [[ -n "${pub}" ]]; then
      printf '        <publish>\n          <topics>\n'
      topic_list_xml "${pub}"
      printf '          </topics>\n        </publish>\n'
    fi
    partitioned_xml_lines publish "${pub_part}"
    if [[ -n "${sub}" ]]; then
      printf '        <subscribe>\n          <topics>\n'
      topic_list_xml "${sub}"
      printf '          </topics>\n        </subscribe>\n'
    fi
    partitioned_xml_lines subscribe "${sub_part}"
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } > "${dir}/permissions.xml"
  sign_document "${dir}/permissions.xml" "${dir}/permissions.p7s"
}

# One topic rule: access control, discovery and liveliness protection on; $2: the data/metadata
# protection of the topic's own endpoints (NONE, SIGN or ENCRYPT) on top of the message protection.
topic_rule() {
  cat <<EOF
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$2</metadata_protection_kind>
          <data_protection_kind>$2</data_protection_kind>
        </topic_rule>
EOF
}

write_governance() {
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Governance of the CDCR domains ${domain_min}-${domain_max} (made by deploy/security/make_pki.sh,
     docs/security.md). The first topic rule whose expression matches a topic applies. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>${domain_min}</min><max>${domain_max}</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <!-- The whole RTPS message of every authenticated participant is encrypted (AES-GCM with the
           sender's key): every topic, so the control topics too. Not per topic (data and metadata
           protection below): with per-topic keys each endpoint pair exchanges crypto tokens, and
           Fast DDS 2.9.1 left a pair of services unmatched in most start-ups of the whole system
           on the loaded test machine; with the message-level key far fewer (docs/security.md,
           "Known limitation"). -->
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
EOF
    # Every topic under read and write access control (the permissions documents decide who), its
    # discovery and liveliness protected. The payloads are encrypted by rtps_protection_kind above;
    # sim/clock and sim/step_ack (the lockstep protocol of the simulation: nothing secret, but a
    # forged acknowledgement would step the plant) get exactly the same as the control topics.
    topic_rule "rig/*" NONE
    topic_rule "cdcr/*" NONE
    topic_rule "sim/*" NONE
    # Any other topic (a tool's own, a future one): no permissions document grants it.
    topic_rule "*" NONE
    cat <<EOF
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
  } > "${out_dir}/governance.xml"
  sign_document "${out_dir}/governance.xml" "${out_dir}/governance.p7s"
}

# Revokes NAME's current certificate (its serial in the identity CA's database).
revoke_identity() {
  local name="$1" cert="${out_dir}/$1/cert.pem"
  [[ -f "${cert}" ]] || die_usage "--revoke '${name}': no certificate ${cert}"
  run_openssl "revoke ${name}" ca -config "${ca_dir}/identity_ca/openssl.cnf" -revoke "${cert}" -crl_reason keyCompromise
}

write_crl() {
  run_openssl "CRL" ca -gencrl -config "${ca_dir}/identity_ca/openssl.cnf" -out "${out_dir}/crl.pem"
}

# ---- main ----------------------------------------------------------------------------------------

if (( only_revoke == 1 )) && [[ ${#revoke[@]} -gt 0 && -f "${ca_dir}/identity_ca/openssl.cnf" ]]; then
  for name in "${revoke[@]}"; do revoke_identity "${name}"; done
  write_crl
  echo "make_pki.sh: revoked ${revoke[*]} in ${out_dir}/crl.pem (copy it to every host: DIR/crl.pem)"
  exit 0
fi

for name in "${expired[@]+"${expired[@]}"}" "${revoke[@]+"${revoke[@]}"}"; do
  is_identity "${name}" || die_usage "'${name}' is not an identity (identities: ${identities[*]})"
done

if [[ -e "${out_dir}" && -n "$(ls -A "${out_dir}" 2>/dev/null)" ]]; then
  (( force == 1 )) || die_usage "--out '${out_dir}' is not empty (--force replaces it)"
  rm -rf "${out_dir}"
fi
mkdir -p "${out_dir}"
out_dir="$(cd "${out_dir}" && pwd)"
ca_dir="${out_dir}/ca"
umask 077

# Two CAs: the identity CA says who a participant is, the permissions CA what it may do. Kept apart
# so that issuing a certificate to a new machine cannot by itself grant it any topic.
make_ca identity_ca
make_ca permissions_ca
cp "${ca_dir}/identity_ca/cert.pem" "${out_dir}/identity_ca.pem"
cp "${ca_dir}/permissions_ca/cert.pem" "${out_dir}/permissions_ca.pem"

write_governance
for name in "${identities[@]}"; do
  is_expired=0
  for e in "${expired[@]+"${expired[@]}"}"; do [[ "${e}" == "${name}" ]] && is_expired=1; done
  make_identity_cert "${name}" "${is_expired}"
  write_permissions "${name}"
done
for name in "${revoke[@]+"${revoke[@]}"}"; do revoke_identity "${name}"; done
write_crl
# Public files readable by the services' user; keys stay 0600.
chmod 755 "${out_dir}"
find "${out_dir}" -mindepth 1 -maxdepth 1 -type d ! -name ca -exec chmod 755 {} +
find "${out_dir}" -name '*.pem' ! -name key.pem -exec chmod 644 {} +
find "${out_dir}" \( -name '*.p7s' -o -name '*.xml' \) -exec chmod 644 {} +

echo "make_pki.sh: ${out_dir}: identities ${identities[*]}; domains ${domain_min}-${domain_max}; ${days} days" \
  "${expired[*]+; expired: ${expired[*]}}${revoke[*]+; revoked: ${revoke[*]}}"
