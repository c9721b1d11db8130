#!/usr/bin/env bash
# Makes what the two-host link's mutual TLS needs ([link.tls], docs/TWO_HOSTS.md): a
# private certificate authority and a certificate for each host, signed by it.
#
#   deploy/make-link-certs.sh DIR NAME[=SAN,...] [NAME[=SAN,...] ...]
#   deploy/make-link-certs.sh /root/vservo-pki robot=IP:192.168.1.10,DNS:robot.local vision
#
# Writes into DIR:
# - ca.pem (give it to both hosts as root_ca_certificate) and ca.key (the authority's
#   key: keep it off both robots; whoever holds it can certify a host that steers);
#   an existing pair in DIR is reused, to add a host later;
# - NAME.pem and NAME.key (mode 0600) for each NAME: the certificate's common name
#   (CN) is NAME, which the other host pins as peer_common_name. SAN lists the
#   addresses the host is reached at (a listener's must include the address in the
#   connector's tls/ endpoint: IP:ADDRESS or DNS:NAME); IP:127.0.0.1 and
#   DNS:localhost are always added.
# Keys are EC P-256; certificates are valid for DAYS (default 825) days:
#   DAYS=365 deploy/make-link-certs.sh ...
set -euo pipefail
if (($# < 2)); then
  echo "usage: $0 DIR NAME[=SAN,...] [NAME[=SAN,...] ...]  (e.g. $0 pki robot=IP:192.168.1.10 vision)" >&2
  exit 2
fi
command -v openssl >/dev/null || { echo "make-link-certs: openssl is not installed (apt-get install openssl)" >&2; exit 1; }
dir=$1
shift
days=${DAYS:-825}
mkdir -p "$dir"
cd "$dir"
umask 077
if [[ -e ca.key && -e ca.pem ]]; then
  echo "make-link-certs: using the authority in $dir/ca.pem" >&2
elif [[ -e ca.key || -e ca.pem ]]; then
  echo "make-link-certs: $dir has only one of ca.key and ca.pem; remove it or restore the other" >&2
  exit 1
else
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out ca.key 2>/dev/null
  openssl req -x509 -new -key ca.key -out ca.pem -days "$days" \
    -subj "/CN=vservo link authority $(date -u +%Y%m%dT%H%M%SZ)" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign"
  chmod 0644 ca.pem
  echo "make-link-certs: new authority $dir/ca.pem (keep $dir/ca.key off the robots)" >&2
fi
for spec in "$@"; do
  name=${spec%%=*}
  san=""
  [[ "$spec" == *=* ]] && san=${spec#*=}
  if [[ ! "$name" =~ ^[A-Za-z0-9_.-]{1,64}$ ]]; then
    echo "make-link-certs: $name: a host's name is 1-64 letters, digits, '.', '-' or '_'" >&2
    exit 2
  fi
  alt="IP:127.0.0.1,DNS:localhost${san:+,$san}"
  printf 'basicConstraints=CA:FALSE\nsubjectAltName=%s\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n' "$alt" > "$name.ext"
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$name.key" 2>/dev/null
  openssl req -new -key "$name.key" -out "$name.csr" -subj "/CN=$name"
  openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca.key -CAcreateserial \
    -out "$name.pem" -days "$days" -extfile "$name.ext" 2>/dev/null
  rm -f "$name.csr" "$name.ext"
  chmod 0600 "$name.key"
  chmod 0644 "$name.pem"
  echo "make-link-certs: $dir/$name.pem (CN=$name, $alt) and $dir/$name.key" >&2
done
