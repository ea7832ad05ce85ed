//! The fleet's certificates, made with rcgen: one self-signed CA, and per node an ECDSA P-256 key with a certificate
//! the CA signs — the router's for server authentication under the names clients dial, each client's for client
//! authentication with its subject as common name (as `agent/tests/security.rs` makes them). A certificate kept from
//! an earlier run is checked with x509-parser: it must name its subject, hold its key's public half and carry the
//! fleet CA's signature.

use std::collections::BTreeSet;
use std::net::IpAddr;
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose, PublicKeyData, SerialNumber,
};
use x509_parser::certificate::X509Certificate;
use x509_parser::extensions::GeneralName;
use x509_parser::time::ASN1Time;

use super::FleetError;

/// The CA's common name.
pub const CA_NAME: &str = "ars fleet ca";
/// The CA's validity in days; node certificates are made for the fleet's `cert_days`.
pub const CA_DAYS: u32 = 3650;
/// A kept certificate that expires within this many days gets a note.
pub const RENEW_NOTE_DAYS: i64 = 30;
/// Validity starts this long before now, for nodes whose clock runs behind.
const BACKDATE_SECS: i64 = 24 * 3600;

/// The fleet CA, loaded to sign with.
pub struct Ca {
    issuer: Issuer<'static, KeyPair>,
    cert_pem: Vec<u8>,
}

fn cert_err(subject: &str) -> impl FnOnce(rcgen::Error) -> FleetError + '_ {
    move |source| FleetError::Certificate {
        subject: subject.to_string(),
        source,
    }
}

fn bad(path: &Path, why: impl Into<String>) -> FleetError {
    FleetError::Inconsistent {
        path: path.to_path_buf(),
        why: why.into(),
    }
}

/// A new private key.
pub fn new_key(subject: &str) -> Result<KeyPair, FleetError> {
    KeyPair::generate().map_err(cert_err(subject))
}

/// The private key in `pem` (PKCS#8, as rcgen and OpenSSL 3 write it).
pub fn load_key(pem: &[u8], path: &Path) -> Result<KeyPair, FleetError> {
    let text = std::str::from_utf8(pem).map_err(|_| bad(path, "not a PEM private key"))?;
    KeyPair::from_pem(text).map_err(|e| bad(path, format!("not a usable private key: {e}")))
}

fn now_secs() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0)
}

/// Valid from a day ago for `days` days, with a random serial number (rcgen's default is derived from the key, which a
/// renewed certificate keeps).
fn stamp(p: &mut CertificateParams, days: u32, subject: &str) -> Result<(), FleetError> {
    let now = now_secs();
    let time = |secs: i64| {
        ASN1Time::from_timestamp(secs)
            .map(|t| t.to_datetime())
            .map_err(|e| FleetError::Clock(format!("{subject}: validity ends out of range: {e}")))
    };
    p.not_before = time(now - BACKDATE_SECS)?;
    p.not_after = time(now + i64::from(days) * 24 * 3600)?;
    let mut serial = [0u8; 16];
    super::random(&mut serial)?;
    // Positive and 16 bytes long as DER writes it.
    serial[0] = (serial[0] & 0x7f) | 0x40;
    p.serial_number = Some(SerialNumber::from_slice(&serial));
    Ok(())
}

fn ca_params(days: u32) -> Result<CertificateParams, FleetError> {
    let mut p = CertificateParams::new(Vec::<String>::new()).map_err(cert_err(CA_NAME))?;
    // It signs node certificates only, no other CA.
    p.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    p.distinguished_name.push(DnType::CommonName, CA_NAME);
    p.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    stamp(&mut p, days, CA_NAME)?;
    Ok(p)
}

/// The CA's certificate (PEM) for its key `key`: a new CA, or the certificate of a CA whose key was kept (a
/// certificate with the same name and key verifies what the lost one signed).
pub fn ca_cert(key: &KeyPair) -> Result<String, FleetError> {
    let p = ca_params(CA_DAYS)?;
    Ok(p.self_signed(key).map_err(cert_err(CA_NAME))?.pem())
}

/// The CA in `cert_pem` with its key `key` (read from `cert_path`): a CA certificate whose public key is `key`'s.
pub fn load_ca(cert_pem: &[u8], key: KeyPair, cert_path: &Path) -> Result<Ca, FleetError> {
    let (_, pem) = x509_parser::pem::parse_x509_pem(cert_pem)
        .map_err(|e| bad(cert_path, format!("not a PEM certificate: {e}")))?;
    let cert = pem
        .parse_x509()
        .map_err(|e| bad(cert_path, format!("not an X.509 certificate: {e}")))?;
    if !cert.is_ca() {
        return Err(bad(cert_path, "not a CA certificate"));
    }
    if cert.public_key().subject_public_key.data.as_ref() != key.der_bytes() {
        return Err(bad(cert_path, "does not belong to the key certs/ca.key"));
    }
    let text =
        std::str::from_utf8(cert_pem).map_err(|_| bad(cert_path, "not a PEM certificate"))?;
    let issuer = Issuer::from_ca_cert_pem(text, key)
        .map_err(|e| bad(cert_path, format!("cannot sign with it: {e}")))?;
    Ok(Ca {
        issuer,
        cert_pem: cert_pem.to_vec(),
    })
}

/// A certificate (PEM) for `key`, CN `subject`, with subject alternative names `sans` (IP addresses or DNS names),
/// for server authentication (the router) or client authentication (everyone else).
pub fn node_cert(
    ca: &Ca,
    key: &KeyPair,
    subject: &str,
    sans: &[String],
    server: bool,
    days: u32,
) -> Result<String, FleetError> {
    let mut p = CertificateParams::new(sans.to_vec()).map_err(cert_err(subject))?;
    p.distinguished_name.push(DnType::CommonName, subject);
    p.extended_key_usages = vec![if server {
        ExtendedKeyUsagePurpose::ServerAuth
    } else {
        ExtendedKeyUsagePurpose::ClientAuth
    }];
    stamp(&mut p, days, subject)?;
    Ok(p.signed_by(key, &ca.issuer)
        .map_err(cert_err(subject))?
        .pem())
}

/// What a kept certificate says that the run reports.
#[derive(Debug)]
pub struct Kept {
    /// Days until it expires (negative: expired).
    pub days_left: i64,
    /// Its expiry, as x509-parser prints it.
    pub not_after: String,
}

/// Why a kept certificate does not fit the fleet; the message says what it holds and what the fleet expects.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum KeptCertError {
    #[error("not a PEM certificate: {0}")]
    NotPem(String),
    #[error("not an X.509 certificate: {0}")]
    NotX509(String),
    #[error("its common name is {found:?}, the fleet's subject is {subject:?}")]
    CommonName {
        found: Option<String>,
        subject: String,
    },
    #[error("it does not belong to its key (the .key beside it)")]
    WrongKey,
    #[error("the CA certificate: {0}")]
    BadCa(String),
    #[error("it was not signed by this fleet's CA (certs/ca.pem)")]
    NotSignedByCa,
    #[error("it names {found:?}, the fleet's router hosts are {expected:?}")]
    Names {
        found: BTreeSet<String>,
        expected: BTreeSet<String>,
    },
}

/// Checks a kept certificate: CN `subject`, the public half of `key`, signed by `ca`, and (when given) exactly the
/// names `sans`. The error says what is wrong.
pub fn check_node_cert(
    ca: &Ca,
    cert_pem: &[u8],
    key: &KeyPair,
    subject: &str,
    sans: Option<&[String]>,
) -> Result<Kept, KeptCertError> {
    let (_, pem) = x509_parser::pem::parse_x509_pem(cert_pem)
        .map_err(|e| KeptCertError::NotPem(e.to_string()))?;
    let cert = pem
        .parse_x509()
        .map_err(|e| KeptCertError::NotX509(e.to_string()))?;
    let cn = cert
        .subject()
        .iter_common_name()
        .next()
        .and_then(|a| a.as_str().ok());
    if cn != Some(subject) {
        return Err(KeptCertError::CommonName {
            found: cn.map(str::to_string),
            subject: subject.to_string(),
        });
    }
    if cert.public_key().subject_public_key.data.as_ref() != key.der_bytes() {
        return Err(KeptCertError::WrongKey);
    }
    let (_, ca_pem) = x509_parser::pem::parse_x509_pem(&ca.cert_pem)
        .map_err(|e| KeptCertError::BadCa(e.to_string()))?;
    let ca_cert = ca_pem
        .parse_x509()
        .map_err(|e| KeptCertError::BadCa(e.to_string()))?;
    cert.verify_signature(Some(ca_cert.public_key()))
        .map_err(|_| KeptCertError::NotSignedByCa)?;
    if let Some(want) = sans {
        let have = names(&cert);
        let want: BTreeSet<String> = want.iter().map(|h| canonical(h)).collect();
        if have != want {
            return Err(KeptCertError::Names {
                found: have,
                expected: want,
            });
        }
    }
    let not_after = cert.validity().not_after;
    Ok(Kept {
        days_left: (not_after.timestamp() - now_secs()).div_euclid(24 * 3600),
        not_after: not_after.to_string(),
    })
}

/// An IP address in its canonical spelling, a DNS name as it is.
fn canonical(host: &str) -> String {
    host.parse::<IpAddr>()
        .map(|ip| ip.to_string())
        .unwrap_or_else(|_| host.to_string())
}

/// A certificate's subject alternative names (DNS names and IP addresses).
fn names(cert: &X509Certificate<'_>) -> BTreeSet<String> {
    let Ok(Some(san)) = cert.subject_alternative_name() else {
        return BTreeSet::new();
    };
    san.value
        .general_names
        .iter()
        .filter_map(|n| match n {
            GeneralName::DNSName(d) => Some(d.to_string()),
            GeneralName::IPAddress(b) => match b.len() {
                4 => <[u8; 4]>::try_from(*b)
                    .ok()
                    .map(|a| IpAddr::from(a).to_string()),
                16 => <[u8; 16]>::try_from(*b)
                    .ok()
                    .map(|a| IpAddr::from(a).to_string()),
                _ => None,
            },
            _ => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn new_ca() -> Ca {
        let key = new_key(CA_NAME).expect("key");
        let pem = ca_cert(&key).expect("ca cert");
        load_ca(pem.as_bytes(), key, Path::new("certs/ca.pem")).expect("ca")
    }

    #[test]
    fn a_kept_certificate_that_does_not_fit_says_what_it_holds() {
        let ca = new_ca();
        let key = new_key("r1").expect("key");
        let sans = vec!["10.0.0.1".to_string()];
        let cert = node_cert(&ca, &key, "r1", &sans, true, 30).expect("cert");
        let cert = cert.as_bytes();
        assert!(check_node_cert(&ca, cert, &key, "r1", Some(&sans)).is_ok());
        let e = check_node_cert(&ca, cert, &key, "r2", None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "its common name is Some(\"r1\"), the fleet's subject is \"r2\""
        );
        let hosts = vec!["router.lan".to_string()];
        let e = check_node_cert(&ca, cert, &key, "r1", Some(&hosts))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("{\"10.0.0.1\"}") && e.contains("{\"router.lan\"}"),
            "{e}"
        );
        let stranger = new_key("r1").expect("key");
        assert_eq!(
            check_node_cert(&ca, cert, &stranger, "r1", None).unwrap_err(),
            KeptCertError::WrongKey
        );
        assert_eq!(
            check_node_cert(&new_ca(), cert, &key, "r1", None).unwrap_err(),
            KeptCertError::NotSignedByCa
        );
        assert!(matches!(
            check_node_cert(&ca, b"junk", &key, "r1", None),
            Err(KeptCertError::NotPem(_))
        ));
    }
}
