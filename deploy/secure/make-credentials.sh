#!/usr/bin/env bash
# DDS Security credentials for the tuning service, made with openssl.
#
#   make-credentials.sh init DIR [--domains MIN-MAX] [--days N]
#       an identity CA and a permissions CA (keys in DIR/private/), and the governance document
#       signed by the permissions CA (DIR/governance.p7s)
#   make-credentials.sh add DIR ROLE NAME [--days N] [--expired]
#       ROLE is coordinator, worker, client, admin or monitor. Makes DIR/NAME/: a private key, a
#       certificate signed by the identity CA (subject CN=NAME,O=nlpid-tuner,OU=ROLE), the
#       permissions of that role bound to that subject, signed by the permissions CA, and a file
#       `role` that tells tunectl the role. A worker's NAME is its --id: it may write only in its
#       own partition tuner.worker.NAME. A client writes and reads only in tuner.tenant.client.NAME
#       (its own jobs); an admin writes in tuner.tenant.admin.NAME and reads every job. Running `add`
#       again for the same NAME replaces its key, certificate and permissions and revokes the old
#       certificate (rotation). --expired makes a certificate whose validity ended in the past.
#   make-credentials.sh revoke DIR NAME
#       revokes NAME's certificate; its folder is removed
#   Both rewrite DIR/crl.pem, the identity CA's revocation list, which every host needs.
#   make-credentials.sh all DIR [--workers "w1 w2"] [--clients "c1"] [--admins "a1"] [--monitors "m1"]
#       init, then a coordinator named "coordinator" and the named workers, clients, admins,
#       monitors.
#
# A host needs DIR/identity_ca.pem, DIR/permissions_ca.pem, DIR/governance.p7s, DIR/crl.pem and
# the folder of each participant it runs; DIR/private/ (the CA keys) never leaves the machine
# that signs.
set -euo pipefail

ORG=nlpid-tuner
DOMAINS=0-230
DAYS=825

die() { echo "make-credentials: $*" >&2; exit 2; }
usage() { awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0" >&2; exit 2; }

command -v openssl >/dev/null || die "openssl is not installed (apt-get install openssl)"

# openssl's `ca` command keeps its state in files; one minimal configuration per CA.
write_ca_conf() {
  local dir=$1 name=$2
  mkdir -p "$dir/private/$name.db"
  : > "$dir/private/$name.db/index.txt"
  [ -f "$dir/private/$name.db/serial" ] || openssl rand -hex 16 > "$dir/private/$name.db/serial"
  cat > "$dir/private/$name.cnf" <<EOF
[ ca ]
default_ca = this
[ this ]
dir = $dir/private/$name.db
database = \$dir/index.txt
serial = \$dir/serial
new_certs_dir = \$dir
certificate = $dir/$name.pem
private_key = $dir/private/$name.key
default_md = sha256
policy = anything
unique_subject = no
copy_extensions = none
email_in_dn = no
# The revocation list is read when a participant starts; an expired list fails every handshake,
# so it lasts as long as the CA (make-credentials.sh rewrites it on every add and revoke).
default_crl_days = $((DAYS * 4))
[ anything ]
commonName = supplied
organizationName = optional
organizationalUnitName = optional
[ leaf ]
basicConstraints = critical, CA:false
keyUsage = critical, digitalSignature, keyAgreement
EOF
}

make_ca() {
  local dir=$1 name=$2 cn=$3
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/private/$name.key" 2>/dev/null
  chmod 600 "$dir/private/$name.key"
  openssl req -x509 -new -key "$dir/private/$name.key" -sha256 -days $((DAYS * 4)) \
    -subj "/O=$ORG/CN=$cn" -out "$dir/$name.pem" \
    -addext "basicConstraints=critical,CA:true" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature"
  write_ca_conf "$dir" "$name"
}

# S/MIME signature by the permissions CA, the form DDS Security expects for its XML documents.
sign_document() {
  local dir=$1 xml=$2 out=$3
  openssl smime -sign -in "$xml" -text -out "$out" -signer "$dir/permissions_ca.pem" \
    -inkey "$dir/private/permissions_ca.key"
}

check_domains() {
  [[ $DOMAINS =~ ^[0-9]+-[0-9]+$ ]] || die "--domains '$DOMAINS': expected MIN-MAX, e.g. 0-230"
}

domains_xml() {
  local min=${DOMAINS%-*} max=${DOMAINS#*-}
  echo "<domains><id_range><min>$min</min><max>$max</max></id_range></domains>"
}

write_governance() {
  local dir=$1
  cat > "$dir/governance.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Only authenticated participants whose permissions admit them join; discovery, liveliness and
     every topic's data and metadata are encrypted (AES-GCM, which also authenticates them); every
     RTPS message is signed; reading and writing are checked against the permissions. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      $(domains_xml)
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
  sign_document "$dir" "$dir/governance.xml" "$dir/governance.p7s"
}

# One <publish> or <subscribe> block: KIND, PARTITION ("" = the default partition), TOPICS...
rule() {
  local kind=$1 partition=$2
  shift 2
  echo "        <$kind>"
  echo "          <topics>"
  for t in "$@"; do echo "            <topic>$t</topic>"; done
  echo "          </topics>"
  echo "          <partitions><partition>$partition</partition></partitions>"
  echo "        </$kind>"
}

# What each role may do (docs/service.md, "Security"). Partition "" is the default partition,
# which must be named: a rule without partitions admits none.
role_rules() {
  local role=$1 name=$2
  case $role in
    coordinator)
      rule publish "" tuner_job_status tuner_job_spec tuner_progress tuner_job_result tuner_worker_status \
        tuner_coordinator
      rule publish "tuner.tenant.*" tuner_job_status tuner_progress tuner_job_result
      rule publish "tuner.worker.*" tuner_eval_request
      rule subscribe "" tuner_result_request tuner_coordinator tuner_job_status
      rule subscribe "tuner.tenant.*" tuner_job_submit tuner_job_control tuner_result_request
      rule subscribe "tuner.worker.*" tuner_worker_info tuner_eval_result
      ;;
    worker)
      rule publish "tuner.worker.$name" tuner_worker_info tuner_eval_result
      rule subscribe "tuner.worker.$name" tuner_eval_request
      rule subscribe "" tuner_job_spec
      ;;
    client)
      rule publish "tuner.tenant.client.$name" tuner_job_submit tuner_job_control tuner_result_request
      rule subscribe "tuner.tenant.client.$name" tuner_job_status tuner_progress tuner_job_result
      rule subscribe "" tuner_worker_status
      ;;
    admin)
      rule publish "tuner.tenant.admin.$name" tuner_job_submit tuner_job_control tuner_result_request
      rule subscribe "" tuner_job_status tuner_progress tuner_job_result tuner_worker_status
      ;;
    monitor)
      rule publish "" tuner_result_request
      rule subscribe "" tuner_job_status tuner_progress tuner_job_result tuner_worker_status
      ;;
  esac
}

write_permissions() {
  local dir=$1 role=$2 name=$3 not_before=$4 not_after=$5
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$role.$name">
      <subject_name>CN=$name,O=$ORG,OU=$role</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        $(domains_xml)
EOF
    role_rules "$role" "$name"
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } > "$dir/$name/permissions.xml"
  sign_document "$dir" "$dir/$name/permissions.xml" "$dir/$name/permissions.p7s"
}

write_crl() {
  local dir=$1
  openssl ca -config "$dir/private/identity_ca.cnf" -gencrl -out "$dir/crl.pem" 2>/dev/null || die "writing the CRL failed"
}

revoke_cert() {
  local dir=$1 cert=$2
  openssl ca -config "$dir/private/identity_ca.cnf" -revoke "$cert" 2>/dev/null ||
    echo "make-credentials: $cert was not issued here or is already revoked" >&2
}

cmd_init() {
  local dir=$1
  [ -f "$dir/identity_ca.pem" ] && die "$dir already holds CAs; remove it or use 'add'"
  mkdir -p "$dir/private"
  chmod 700 "$dir/private"
  make_ca "$dir" identity_ca "$ORG identity CA"
  make_ca "$dir" permissions_ca "$ORG permissions CA"
  write_governance "$dir"
  write_crl "$dir"
  echo "CAs and governance in $dir"
}

cmd_add() {
  local dir=$1 role=$2 name=$3 expired=$4
  [ -f "$dir/private/identity_ca.key" ] || die "$dir has no CAs: run '$0 init $dir' first"
  case $role in coordinator | worker | client | admin | monitor) ;; *) die "role '$role': use coordinator, worker, client, admin or monitor" ;; esac
  [[ $name =~ ^[A-Za-z0-9][A-Za-z0-9._-]*$ ]] || die "name '$name': use letters, digits, '.', '_' and '-' only"
  mkdir -p "$dir/$name"
  local start end nb na
  if [ "$expired" = 1 ]; then
    start=$(date -u -d '-30 days' +%Y%m%d%H%M%SZ)
    end=$(date -u -d '-1 day' +%Y%m%d%H%M%SZ)
    nb=$(date -u -d '-30 days' +%Y-%m-%dT%H:%M:%S)
    na=$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)
  else
    start=$(date -u -d '-1 hour' +%Y%m%d%H%M%SZ)
    end=$(date -u -d "+$DAYS days" +%Y%m%d%H%M%SZ)
    nb=$(date -u -d '-1 hour' +%Y-%m-%dT%H:%M:%S)
    na=$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)
  fi
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/$name/key.pem.new" 2>/dev/null
  chmod 600 "$dir/$name/key.pem.new"
  openssl req -new -key "$dir/$name/key.pem.new" -subj "/CN=$name/O=$ORG/OU=$role" -out "$dir/$name/req.csr"
  openssl ca -batch -notext -config "$dir/private/identity_ca.cnf" -extensions leaf \
    -startdate "$start" -enddate "$end" -in "$dir/$name/req.csr" -out "$dir/$name/cert.pem.new" 2>/dev/null ||
    die "signing the certificate of $name failed"
  rm -f "$dir/$name/req.csr"
  [ -f "$dir/$name/cert.pem" ] && revoke_cert "$dir" "$dir/$name/cert.pem"
  mv "$dir/$name/key.pem.new" "$dir/$name/key.pem"
  mv "$dir/$name/cert.pem.new" "$dir/$name/cert.pem"
  write_crl "$dir"
  write_permissions "$dir" "$role" "$name" "$nb" "$na"
  echo "$role" > "$dir/$name/role"
  echo "$role $name: $dir/$name (valid until $na UTC)"
}

[ $# -ge 2 ] || usage
CMD=$1
DIR=$(mkdir -p "$2" && cd "$2" && pwd)
shift 2
case $CMD in
  init)
    while [ $# -gt 0 ]; do
      case $1 in
        --domains) DOMAINS=$2; shift 2 ;;
        --days) DAYS=$2; shift 2 ;;
        *) die "init: unknown option '$1'" ;;
      esac
    done
    check_domains
    cmd_init "$DIR"
    echo "$DOMAINS" > "$DIR/private/domains"
    ;;
  add)
    [ $# -ge 2 ] || usage
    ROLE=$1 NAME=$2 EXPIRED=0
    shift 2
    while [ $# -gt 0 ]; do
      case $1 in
        --days) DAYS=$2; shift 2 ;;
        --expired) EXPIRED=1; shift ;;
        *) die "add: unknown option '$1'" ;;
      esac
    done
    [ -f "$DIR/private/domains" ] && DOMAINS=$(cat "$DIR/private/domains")
    cmd_add "$DIR" "$ROLE" "$NAME" "$EXPIRED"
    ;;
  revoke)
    [ $# -ge 1 ] || usage
    [ -f "$DIR/$1/cert.pem" ] || die "no certificate for '$1' in $DIR"
    revoke_cert "$DIR" "$DIR/$1/cert.pem"
    write_crl "$DIR"
    rm -rf "${DIR:?}/$1"
    echo "$1 revoked; distribute $DIR/crl.pem to every host and restart its processes"
    ;;
  all)
    WORKERS="" CLIENTS="" ADMINS="" MONITORS=""
    while [ $# -gt 0 ]; do
      case $1 in
        --workers) WORKERS=$2; shift 2 ;;
        --clients) CLIENTS=$2; shift 2 ;;
        --admins) ADMINS=$2; shift 2 ;;
        --monitors) MONITORS=$2; shift 2 ;;
        --domains) DOMAINS=$2; shift 2 ;;
        --days) DAYS=$2; shift 2 ;;
        *) die "all: unknown option '$1'" ;;
      esac
    done
    check_domains
    cmd_init "$DIR"
    echo "$DOMAINS" > "$DIR/private/domains"
    cmd_add "$DIR" coordinator coordinator 0
    for n in $WORKERS; do cmd_add "$DIR" worker "$n" 0; done
    for n in $CLIENTS; do cmd_add "$DIR" client "$n" 0; done
    for n in $ADMINS; do cmd_add "$DIR" admin "$n" 0; done
    for n in $MONITORS; do cmd_add "$DIR" monitor "$n" 0; done
    ;;
  *) usage ;;
esac
