#!/usr/bin/env bash
# Makes everything DDS Security (OMG DDS Security 1.1, Cyclone DDS's
# plugins) needs for a MotionTrack domain, with openssl:
#   identity_ca.pem, permissions_ca.pem   the two CAs' certificates (their
#                                         private keys go to OUT_DIR.ca/, a
#                                         folder of their own that stays off
#                                         the hosts: with them anyone can
#                                         mint identities and permissions)
#   <name>.cert.pem, <name>.key.pem       one identity per program, signed by
#                                         the identity CA (CN=<name>)
#   governance.p7s                        the domain's rules, signed: only
#                                         authenticated participants join;
#                                         discovery and liveliness encrypted;
#                                         Command and CommandReply encrypted;
#                                         tracks, status and previews signed
#   permissions.p7s                       who may do what for DAYS from now,
#                                         signed: "server"
#                                         publishes tracks/status/previews and
#                                         answers commands; "operator" and
#                                         "gateway" send commands and read all;
#                                         "viewer" only reads; anyone else
#                                         (another subject) nothing
# Give a program its files with dds.security (server, gateway YAML) or
# motiontrack-client --security DIR --identity NAME.
#   scripts/make-dds-security.sh OUT_DIR [DAYS (3650)] [extra viewer names...]
set -euo pipefail
out=${1:?usage: make-dds-security.sh OUT_DIR [DAYS] [viewer names...]}
days=${2:-3650}
shift $(( $# > 1 ? 2 : 1 ))
extra_viewers=("$@")
umask 077 # private keys readable by their owner only
mkdir -p "$out" "${out%/}.ca"
keys=$(cd "${out%/}.ca" && pwd)
cd "$out"

ca() { # name subject
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -keyout "$keys/$1.key.pem" -out "$1.pem" -days "$days" -subj "$2" 2> /dev/null
}
identity() { # name
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -keyout "$1.key.pem" -out "$1.csr" -subj "/O=MotionTrack/CN=$1" 2> /dev/null
  openssl x509 -req -in "$1.csr" -CA identity_ca.pem -CAkey "$keys/identity_ca.key.pem" \
    -CAcreateserial -CAserial "$keys/identity_ca.srl" -out "$1.cert.pem" -days "$days" \
    -sha256 2> /dev/null
  rm -f "$1.csr"
}
sign() { # document.xml -> document.p7s, by the permissions CA
  openssl smime -sign -in "$1.xml" -text -out "$1.p7s" -signer permissions_ca.pem \
    -inkey "$keys/permissions_ca.key.pem"
}

ca identity_ca "/O=MotionTrack/CN=MotionTrack Identity CA"
ca permissions_ca "/O=MotionTrack/CN=MotionTrack Permissions CA"
viewers=(viewer "${extra_viewers[@]}")
for name in server operator gateway "${viewers[@]}"; do identity "$name"; done

# 0..230: the most Cyclone's parser takes (the domain ids 231 and 232 cannot be secured).
domains="<domains><id_range><min>0</min><max>230</max></id_range></domains>"
cat > governance.xml <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      $domains
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>motiontrack/Command*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>SIGN</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF

published="<topic>motiontrack/FrameTracks</topic><topic>motiontrack/Track</topic>
          <topic>motiontrack/CameraMotion</topic><topic>motiontrack/StreamStatus</topic>
          <topic>motiontrack/Preview/*</topic>"
# As long as the certificates, DAYS from now (valid from a day back, for
# hosts whose clocks lag).
validity="<validity><not_before>$(date -u -d "-1 day" +%Y-%m-%dT%H:%M:%S)</not_before><not_after>$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)</not_after></validity>"
grant() { # name publish-topics subscribe-topics
  cat <<EOF
    <grant name="$1">
      <subject_name>CN=$1,O=MotionTrack</subject_name>
      $validity
      <allow_rule>
        $domains
        <publish><topics>$2</topics></publish>
        <subscribe><topics>$3</topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
EOF
}
{
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
EOF
  grant server "$published<topic>motiontrack/CommandReply</topic>" "<topic>motiontrack/Command</topic>"
  for op in operator gateway; do
    grant "$op" "<topic>motiontrack/Command</topic>" "$published<topic>motiontrack/CommandReply</topic>"
  done
  for v in "${viewers[@]}"; do grant "$v" "" "$published"; done
  cat <<EOF
  </permissions>
</dds>
EOF
} > permissions.xml
sign governance
sign permissions
echo "make-dds-security: $out: CA certificates, identities (server operator gateway ${viewers[*]}), governance.p7s, permissions.p7s; the CAs' private keys in $keys (keep it off the hosts)"
