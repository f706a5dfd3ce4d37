//! TLS and access control for the pipeline's zenoh sessions.
//!
//! Every zenoh link that leaves the machine is mutual TLS: both ends present a certificate
//! signed by the pipeline's own CA, and the listening bridge's access-control policy
//! (`launch/zenoh/bridge.json5`) tells sessions apart by the certificate's common name:
//! [`Role::Bridge`] (`tct-bridge`) may publish into the graph, [`Role::Monitor`]
//! (`tct-monitor`) may only watch it. `docs/zenoh-security.md` has the whole story.
//!
//! # Layout
//! - [`generate`] writes the CA and one certificate per role into a directory (rcgen).
//! - [`apply_tls`] points a zenoh configuration at a role's files in such a directory.
//! - [`check_exposure`] refuses a session that reaches beyond loopback without mutual TLS and
//!   the access-control policy, unless the caller accepts the exposure (`--insecure`).

use anyhow::{Context, Result};
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose, SanType,
};
use std::net::{IpAddr, Ipv4Addr};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// The CA certificate every session trusts, in the certificate directory.
pub const CA_CERTIFICATE: &str = "ca.pem";
/// The CA's private key: needed only to sign certificates, never by a running session.
pub const CA_PRIVATE_KEY: &str = "ca-key.pem";

/// How long generated certificates are valid, from the moment they are made.
const VALIDITY: Duration = Duration::from_secs(10 * 365 * 24 * 3600);
/// How far back `not_before` lies, so a host whose clock is a little behind accepts them.
const CLOCK_SKEW: Duration = Duration::from_secs(24 * 3600);
/// The organisation in every generated subject.
const ORGANISATION: &str = "TCT robot pipeline";

/// Who a zenoh session is, as its certificate says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// A bridge: part of the graph, may publish into it.
    Bridge,
    /// A monitoring session (`tct monitor`): subscribes and queries only.
    Monitor,
}

impl Role {
    /// Every role.
    pub const ALL: [Role; 2] = [Role::Bridge, Role::Monitor];

    /// Short name, the stem of the role's file names: `bridge`, `monitor`.
    pub fn name(self) -> &'static str {
        match self {
            Role::Bridge => "bridge",
            Role::Monitor => "monitor",
        }
    }

    /// The certificate's subject common name, which the access-control policy matches on.
    pub fn common_name(self) -> &'static str {
        match self {
            Role::Bridge => "tct-bridge",
            Role::Monitor => "tct-monitor",
        }
    }

    /// The role's certificate in `dir`: `<name>.pem`.
    pub fn certificate(self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.pem", self.name()))
    }

    /// The role's private key in `dir`: `<name>-key.pem`.
    pub fn private_key(self, dir: &Path) -> PathBuf {
        dir.join(format!("{}-key.pem", self.name()))
    }
}

/// The common name of host `host`'s own bridge certificate: `tct-bridge-<host>`.
pub fn host_common_name(host: &str) -> String {
    format!("{}-{host}", Role::Bridge.common_name())
}

/// Host `host`'s own bridge certificate in `dir`: `bridge-<host>.pem`.
pub fn host_certificate(dir: &Path, host: &str) -> PathBuf {
    dir.join(format!("{}-{host}.pem", Role::Bridge.name()))
}

/// Host `host`'s own bridge private key in `dir`: `bridge-<host>-key.pem`.
pub fn host_private_key(dir: &Path, host: &str) -> PathBuf {
    dir.join(format!("{}-{host}-key.pem", Role::Bridge.name()))
}

/// Writes a new CA (`ca.pem`, `ca-key.pem`) and, signed by it, a certificate and key per role
/// (`bridge.pem`, `bridge-key.pem`, `monitor.pem`, `monitor-key.pem`) into `dir`, creating it,
/// and one bridge certificate per name in `hosts` (`bridge-<host>.pem`, `bridge-<host>-key.pem`,
/// CN `tct-bridge-<host>`, the same SANs), which the access-control policy tells apart.
///
/// Each role's certificate is good for both ends of a link (serverAuth and clientAuth) and names
/// `sans` (IP addresses as IP SANs, anything else as DNS names) plus `localhost` and `127.0.0.1`:
/// a session connecting to `tls/HOST:PORT` checks that HOST is among them. Private keys are
/// written with mode 0600. Existing files are an error unless `force`. Returns the paths written.
pub fn generate(dir: &Path, sans: &[String], hosts: &[String], force: bool) -> Result<Vec<PathBuf>> {
    generate_valid(dir, sans, hosts, force, (-(CLOCK_SKEW.as_secs() as i64), VALIDITY.as_secs() as i64))
}

/// [`generate`] with every certificate valid from `valid.0` to `valid.1` seconds from now.
fn generate_valid(
    dir: &Path,
    sans: &[String],
    hosts: &[String],
    force: bool,
    valid: (i64, i64),
) -> Result<Vec<PathBuf>> {
    let now = rcgen::date_time_ymd(1970, 1, 1)
        + SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).context("the system clock is before 1970")?;
    let at = |s: i64| {
        let d = Duration::from_secs(s.unsigned_abs());
        if s < 0 { now - d } else { now + d }
    };
    let valid = (at(valid.0), at(valid.1));
    let sans = subject_alt_names(sans)?;
    let mut hosts_once: Vec<&String> = Vec::new();
    for h in hosts {
        anyhow::ensure!(tct_interfaces::zenoh_keys::valid_host(h), "--host {h:?}: letters, digits, '-' and '_' only");
        if !hosts_once.contains(&h) {
            hosts_once.push(h);
        }
    }
    let mut files = vec![(dir.join(CA_CERTIFICATE), false), (dir.join(CA_PRIVATE_KEY), true)];
    // Each certificate to sign: its common name, and the names of its files.
    let mut subjects: Vec<(String, String)> = Vec::new();
    for role in Role::ALL {
        files.push((role.certificate(dir), false));
        files.push((role.private_key(dir), true));
        subjects.push((role.common_name().to_string(), role.name().to_string()));
    }
    for h in &hosts_once {
        files.push((host_certificate(dir, h), false));
        files.push((host_private_key(dir, h), true));
        subjects.push((host_common_name(h), format!("{} {h}", Role::Bridge.name())));
    }
    // All or nothing: look at every file before writing any.
    let existing: Vec<String> =
        files.iter().filter(|(p, _)| p.symlink_metadata().is_ok()).map(|(p, _)| p.display().to_string()).collect();
    anyhow::ensure!(
        force || existing.is_empty(),
        "refusing to overwrite existing certificate files ({}); remove them or pass --force",
        existing.join(", ")
    );
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;

    let params = |cn: &str| {
        let mut p = CertificateParams::default();
        p.distinguished_name = DistinguishedName::new();
        p.distinguished_name.push(DnType::OrganizationName, ORGANISATION);
        p.distinguished_name.push(DnType::CommonName, cn);
        (p.not_before, p.not_after) = valid;
        p.use_authority_key_identifier_extension = true;
        p
    };
    fn sign_err(what: &str) -> impl Fn(rcgen::Error) -> anyhow::Error + '_ {
        move |e| anyhow::anyhow!("making the {what} certificate: {e}")
    }

    let ca_key = KeyPair::generate().map_err(sign_err("CA"))?;
    let mut ca_params = params("tct-ca");
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca_params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let ca_cert = ca_params.self_signed(&ca_key).map_err(sign_err("CA"))?;
    let mut contents = vec![ca_cert.pem(), ca_key.serialize_pem()];
    let issuer = Issuer::new(ca_params, ca_key);
    for (cn, what) in &subjects {
        let key = KeyPair::generate().map_err(sign_err(what))?;
        let mut p = params(cn);
        p.subject_alt_names = sans.clone();
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth];
        let cert = p.signed_by(&key, &issuer).map_err(sign_err(what))?;
        contents.push(cert.pem());
        contents.push(key.serialize_pem());
    }

    let mut written = Vec::with_capacity(files.len());
    for ((path, secret), text) in files.into_iter().zip(contents) {
        write_new(&path, text.as_bytes(), secret, force)?;
        written.push(path);
    }
    Ok(written)
}

/// `sans` as subject alternative names, with `localhost` and `127.0.0.1` added, each once.
fn subject_alt_names(sans: &[String]) -> Result<Vec<SanType>> {
    let mut out = vec![SanType::DnsName("localhost".try_into()?), SanType::IpAddress(IpAddr::V4(Ipv4Addr::LOCALHOST))];
    for s in sans {
        let san = match s.parse::<IpAddr>() {
            Ok(ip) => SanType::IpAddress(ip),
            Err(_) => {
                anyhow::ensure!(
                    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '*')),
                    "subject alternative name {s:?}: neither an IP address nor a DNS name"
                );
                SanType::DnsName(s.as_str().try_into()?)
            }
        };
        if !out.contains(&san) {
            out.push(san);
        }
    }
    Ok(out)
}

/// Writes a file that does not exist (or, with `force`, replaces it); `secret` ones are 0600.
fn write_new(path: &Path, contents: &[u8], secret: bool, force: bool) -> Result<()> {
    use std::io::Write as _;
    if force && path.symlink_metadata().is_ok() {
        // Removed rather than truncated, so the new file gets the new mode and a symlink is not
        // followed.
        std::fs::remove_file(path).with_context(|| format!("removing {}", path.display()))?;
    }
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        opts.mode(if secret { 0o600 } else { 0o644 });
    }
    #[cfg(not(unix))]
    let _ = secret;
    let mut f = opts.open(path).with_context(|| format!("creating {}", path.display()))?;
    f.write_all(contents).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Points `cfg`'s TLS links at `role`'s certificate and key in `dir` (as [`generate`] wrote
/// them) for both listening and connecting, trusting `dir`'s CA, with mutual TLS on: a listener
/// then refuses a peer without a certificate from that CA, and the connecting side presents its
/// own, whose common name the other end's access-control policy matches on.
///
/// `dir` needs `ca.pem` and the role's two files; the CA's key is not read and need not be there.
pub fn apply_tls(cfg: &mut zenoh::Config, dir: &Path, role: Role) -> Result<()> {
    apply_tls_files(cfg, dir, &role.certificate(dir), &role.private_key(dir))
}

/// [`apply_tls`] for the bridge of host `host` in a graph of `graph_hosts`: its own certificate
/// (`bridge-<host>.pem`, CN `tct-bridge-<host>`) when `dir` has one, else the shared `bridge.pem`.
/// Returns whether it is the host's own.
///
/// In a graph across hosts the shared certificate binds no input to its producer (whoever holds
/// `bridge-key.pem` may put every input), so there a host without its own certificate is an
/// error that names the file, unless `shared_across_hosts` (`--shared-bridge-certificate`) opts
/// into the shared one; the caller then warns with [`shared_certificate_warning`].
pub fn apply_bridge_tls(
    cfg: &mut zenoh::Config,
    dir: &Path,
    host: &str,
    graph_hosts: &[String],
    shared_across_hosts: bool,
) -> Result<bool> {
    let (cert, key) = (host_certificate(dir, host), host_private_key(dir, host));
    if cert.is_file() {
        apply_tls_files(cfg, dir, &cert, &key)?;
        return Ok(true);
    }
    let across_hosts = graph_hosts.iter().any(|h| h != host);
    anyhow::ensure!(
        !across_hosts || shared_across_hosts,
        "TLS directory {dir}: {cert} is missing: in a graph across hosts ({hosts}) each bridge needs its \
         host's own certificate, which binds every input to the host that produces it. Make them with \
         `tct tls-certs --out {dir} {flags} --san ADDRESS` (a new CA: give each host ca.pem and its own \
         bridge-HOST.pem and bridge-HOST-key.pem); or pass --shared-bridge-certificate \
         to use the shared bridge.pem, with which any holder of bridge-key.pem can put every input \
         (docs/zenoh-security.md)",
        dir = dir.display(),
        cert = cert.display(),
        hosts = graph_hosts.join(", "),
        flags = host_flags(graph_hosts),
    );
    apply_tls(cfg, dir, Role::Bridge)?;
    Ok(false)
}

/// `--host A --host B ...`: the `tct tls-certs` options of `hosts`.
fn host_flags(hosts: &[String]) -> String {
    hosts.iter().map(|h| format!("--host {h}")).collect::<Vec<_>>().join(" ")
}

/// The warning of a bridge of host `host` on the shared certificate in a graph of `graph_hosts`
/// across hosts (`--shared-bridge-certificate`), printed on every start.
pub fn shared_certificate_warning(host: &str, graph_hosts: &[String]) -> String {
    format!(
        "WARNING: --shared-bridge-certificate: host {host}'s bridge uses the shared bridge.pem (CN {cn}) in a \
         graph across hosts: its inputs are not bound to the hosts that produce them, and anyone who holds \
         bridge-key.pem can put them (motor commands included). Make per-host certificates with `tct tls-certs \
         {flags}` (docs/zenoh-security.md).",
        cn = Role::Bridge.common_name(),
        flags = host_flags(graph_hosts),
    )
}

/// The warning of a TLS directory `dir` that holds the CA's private key, if it does: nothing at
/// run time needs it, and whoever can read it (on a robot, anyone with its files) can make
/// certificates of any role, a bridge's included. Printed on every start of a session using `dir`.
pub fn ca_key_warning(dir: &Path) -> Option<String> {
    let key = dir.join(CA_PRIVATE_KEY);
    key.exists().then(|| {
        format!(
            "WARNING: {} is in the TLS directory: nothing at run time needs the CA's key, and whoever can read it \
             can make certificates of any role. Keep it only where certificates are made (docs/zenoh-security.md).",
            key.display()
        )
    })
}

/// Points `cfg`'s TLS links at `cert` and `key`, trusting `dir`'s CA, with mutual TLS on.
/// Checks, before a session opens, what would otherwise fail only in the TLS handshake with a
/// peer, where zenoh retries in silence: that the CA's certificate and `cert` are within their
/// validity window by this machine's clock, and that `cert` is signed by the directory's CA (a
/// CA made by another `tct tls-certs` run is the common mistake). Signatures of algorithms it
/// does not know (other than ECDSA and Ed25519) are left to the handshake.
fn check_certificate(dir: &Path, cert: &Path) -> Result<()> {
    use x509_parser::prelude::*;
    let ca_path = dir.join(CA_CERTIFICATE);
    // A missing file is named by the caller.
    if !(cert.is_file() && ca_path.is_file()) {
        return Ok(());
    }
    fn der_of(path: &Path) -> Result<Vec<u8>> {
        let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        let (_, pem) =
            parse_x509_pem(&text).map_err(|e| anyhow::anyhow!("{}: not a PEM certificate ({e})", path.display()))?;
        Ok(pem.contents)
    }
    fn parsed<'a>(path: &Path, der: &'a [u8]) -> Result<X509Certificate<'a>> {
        let (_, c) = parse_x509_certificate(der)
            .map_err(|e| anyhow::anyhow!("{}: not an X.509 certificate ({e})", path.display()))?;
        Ok(c)
    }
    let remake =
        || format!("make new ones with `tct tls-certs --out {} --force` (docs/zenoh-security.md)", dir.display());
    let (ca_der, der) = (der_of(&ca_path)?, der_of(cert)?);
    let (ca, c) = (parsed(&ca_path, &ca_der)?, parsed(cert, &der)?);
    let now = ASN1Time::now();
    for (path, x) in [(ca_path.as_path(), &ca), (cert, &c)] {
        let v = x.validity();
        anyhow::ensure!(
            now >= v.not_before,
            "{}: not valid before {} and this machine's clock says {now}: set the clock, or {}",
            path.display(),
            v.not_before,
            remake()
        );
        anyhow::ensure!(now <= v.not_after, "{}: expired on {}: {}", path.display(), v.not_after, remake());
    }
    anyhow::ensure!(
        signed_by(&c, &ca) != Some(false),
        "{}: not signed by {} (the CA of another `tct tls-certs` run?): each machine needs the ca.pem of the run \
         that made its certificate; copy that one, or {}",
        cert.display(),
        ca_path.display(),
        remake()
    );
    Ok(())
}

/// Whether `ca`'s key made `c`'s signature; `None` for an algorithm not checked here.
fn signed_by(
    c: &x509_parser::certificate::X509Certificate<'_>,
    ca: &x509_parser::certificate::X509Certificate<'_>,
) -> Option<bool> {
    use ring::signature;
    use x509_parser::oid_registry::{
        OID_EC_P256, OID_NIST_EC_P384, OID_SIG_ECDSA_WITH_SHA256, OID_SIG_ECDSA_WITH_SHA384, OID_SIG_ED25519,
    };
    let key = ca.public_key();
    let curve = key.algorithm.parameters.as_ref().and_then(|p| p.as_oid().ok());
    let alg = &c.signature_algorithm.algorithm;
    let verify: &dyn signature::VerificationAlgorithm = if *alg == OID_SIG_ED25519 {
        &signature::ED25519
    } else if *alg == OID_SIG_ECDSA_WITH_SHA256 && curve == Some(OID_EC_P256) {
        &signature::ECDSA_P256_SHA256_ASN1
    } else if *alg == OID_SIG_ECDSA_WITH_SHA384 && curve == Some(OID_NIST_EC_P384) {
        &signature::ECDSA_P384_SHA384_ASN1
    } else {
        return None;
    };
    let tbs: &[u8] = c.tbs_certificate.as_ref();
    Some(
        signature::UnparsedPublicKey::new(verify, &key.subject_public_key.data)
            .verify(tbs, &c.signature_value.data)
            .is_ok(),
    )
}

fn apply_tls_files(cfg: &mut zenoh::Config, dir: &Path, cert: &Path, key: &Path) -> Result<()> {
    let file = |path: PathBuf| -> Result<String> {
        anyhow::ensure!(
            path.is_file(),
            "TLS directory {}: {} is missing (make the certificates with `tct tls-certs --out {}`)",
            dir.display(),
            path.display(),
            dir.display()
        );
        let path = std::fs::canonicalize(&path).with_context(|| format!("resolving {}", path.display()))?;
        let path = path.to_str().with_context(|| format!("{}: not UTF-8", path.display()))?;
        Ok(serde_json::to_string(path)?)
    };
    check_certificate(dir, cert)?;
    let ca = file(dir.join(CA_CERTIFICATE))?;
    let cert = file(cert.to_path_buf())?;
    let key = file(key.to_path_buf())?;
    for (k, v) in [
        ("root_ca_certificate", &ca),
        ("listen_certificate", &cert),
        ("listen_private_key", &key),
        ("connect_certificate", &cert),
        ("connect_private_key", &key),
        ("enable_mtls", &"true".to_string()),
    ] {
        let k = format!("transport/link/tls/{k}");
        cfg.insert_json5(&k, v)
            .map_err(|e| anyhow::anyhow!("zenoh config {k} = {v}: {}", crate::session::zenoh_message(&e)))?;
    }
    Ok(())
}

/// Binds what a bridge takes in to the hosts of the graph, for a bridge whose hosts have their own
/// certificates ([`host_common_name`]): extends `cfg`'s access-control policy (which must be on,
/// with default deny, and name a subject for `tct-bridge`) so that on this bridge's links
///
/// - every graph host's certificate gets the rules of `tct-bridge`;
/// - a `put` or `delete` on an imported service's key `tct/<robot>/<service>` comes in only from
///   the certificate of the host that produces it (`imports`: service key and producing host;
///   a service without a producing host, such as the statistics every host sends, is left as it is);
/// - a liveliness token `tct/<robot>/ready/<host>` and a reply on `tct/<robot>/bridge/<host>`
///   come in only from `tct-bridge-<host>`;
/// - the shared `tct-bridge` certificate is refused all of these and every refusal
///   (`tct/<robot>/refused/**`), which only the graph hosts' certificates may send.
///
/// A matching deny rule of a subject wins over its allow rules (zenoh's `authorization.rs`).
pub fn bind_hosts(
    cfg: &mut zenoh::Config,
    robot: &str,
    graph_hosts: &[String],
    imports: &[(String, String)],
) -> Result<()> {
    use serde_json::{Value, json};
    let acl_json = cfg
        .get_json("access_control")
        .map_err(|e| anyhow::anyhow!("zenoh config access_control: {}", crate::session::zenoh_message(&e)))?;
    let mut acl: Value = serde_json::from_str(&acl_json).context("zenoh config access_control")?;
    anyhow::ensure!(
        acl["enabled"] == json!(true) && acl["default_permission"] == json!("deny"),
        "per-host bridge certificates are in use, but the zenoh configuration has no access control with \
         default deny: they would bind nothing. Give --zenoh-config launch/zenoh/bridge.json5 (docs/zenoh-security.md)"
    );
    let shared_cn = Role::Bridge.common_name();
    let ids = |v: &Value| -> Vec<String> {
        v.as_array().into_iter().flatten().filter_map(|x| x.as_str().map(str::to_string)).collect()
    };
    // The subjects of the shared bridge certificate, and the rules their policies give them.
    let shared_subjects: Vec<String> = acl["subjects"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|s| ids(&s["cert_common_names"]).iter().any(|c| c == shared_cn))
        .filter_map(|s| s["id"].as_str().map(str::to_string))
        .collect();
    let mut bridge_rules: Vec<String> = Vec::new();
    for p in acl["policies"].as_array().into_iter().flatten() {
        if ids(&p["subjects"]).iter().any(|s| shared_subjects.contains(s)) {
            for r in ids(&p["rules"]) {
                if !bridge_rules.contains(&r) {
                    bridge_rules.push(r);
                }
            }
        }
    }
    anyhow::ensure!(
        !bridge_rules.is_empty(),
        "the access-control policy gives the bridge certificate ({shared_cn}) no rules: per-host certificates \
         would get none either"
    );
    for (service, producer) in imports {
        anyhow::ensure!(
            graph_hosts.contains(producer),
            "import {service}: its producing host {producer} is not a host of the graph ({})",
            graph_hosts.join(", ")
        );
    }
    let mut rules = Vec::new();
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    // The deny rules of one speaker: a graph host, or the shared certificate (`None`).
    let mut deny = |speaker: Option<&str>| -> Vec<String> {
        let tag = speaker.map_or_else(|| "shared".to_string(), |h| format!("host-{h}"));
        let not_from = |h: &str| speaker != Some(h);
        let mut out = Vec::new();
        let mut rule = |what: &str, messages: &[&str], keys: Vec<String>| {
            if keys.is_empty() {
                return;
            }
            let id = format!("deny-{what}-{tag}");
            rules.push(json!({
                "id": id, "permission": "deny", "flows": ["ingress"], "messages": messages, "key_exprs": keys,
            }));
            out.push(id);
        };
        let inputs = imports
            .iter()
            .filter(|(_, p)| not_from(p))
            .map(|(s, _)| tct_interfaces::zenoh_keys::topic(robot, s))
            .collect();
        rule("inputs", &["put", "delete"], inputs);
        let others: Vec<&String> = graph_hosts.iter().filter(|h| not_from(h)).collect();
        rule(
            "ready",
            &["liveliness_token"],
            others.iter().map(|h| tct_interfaces::zenoh_keys::ready(robot, h)).collect(),
        );
        rule("status", &["reply"], others.iter().map(|h| tct_interfaces::zenoh_keys::bridge(robot, h)).collect());
        if speaker.is_none() {
            rule("refusals", &["put", "delete"], vec![format!("tct/{robot}/refused/**")]);
            rule("tokens", &["liveliness_token"], vec![format!("tct/{robot}/ready/**")]);
        }
        out
    };
    for h in graph_hosts {
        let subject = format!("host-{h}");
        let mut own = bridge_rules.clone();
        own.extend(deny(Some(h)));
        subjects.push(json!({ "id": subject, "cert_common_names": [host_common_name(h)] }));
        policies.push(json!({ "id": subject, "rules": own, "subjects": [subject] }));
    }
    let shared_deny = deny(None);
    for p in acl["policies"].as_array_mut().into_iter().flatten() {
        if ids(&p["subjects"]).iter().any(|s| shared_subjects.contains(s))
            && let Some(r) = p["rules"].as_array_mut()
        {
            r.extend(shared_deny.iter().map(|id| json!(id)));
        }
    }
    for (field, new) in [("rules", rules), ("subjects", subjects), ("policies", policies)] {
        match acl[field].as_array_mut() {
            Some(list) => list.extend(new),
            None => anyhow::bail!("zenoh config access_control/{field}: not a list"),
        }
    }
    let text = serde_json::to_string(&acl)?;
    cfg.insert_json5("access_control", &text)
        .map_err(|e| anyhow::anyhow!("zenoh config access_control: {}", crate::session::zenoh_message(&e)))?;
    Ok(())
}

/// Whether a zenoh endpoint (`PROTO/ADDRESS[?metadata][#config]`) stays on this machine: its
/// address is in 127.0.0.0/8, `::1` or `localhost`. Anything else, the unspecified addresses
/// `0.0.0.0` and `[::]` (every interface) and any other name included, is not.
pub fn is_loopback_endpoint(endpoint: &str) -> bool {
    let Some((_, address)) = endpoint.split_once('/') else { return false };
    let address = address.split(['?', '#']).next().unwrap_or_default();
    let host = match address.strip_prefix('[') {
        Some(v6) => v6.split_once(']').map_or("", |(h, _)| h),
        None => address.rsplit_once(':').map_or(address, |(h, _)| h),
    };
    host.eq_ignore_ascii_case("localhost") || host.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The endpoints `cfg` listens on and connects to, for its mode.
pub fn endpoints(cfg: &zenoh::Config) -> Vec<String> {
    let mode = cfg.get_json("mode").ok().and_then(|m| serde_json::from_str::<String>(&m).ok());
    let mode = mode.unwrap_or_else(|| "peer".into());
    let mut out = Vec::new();
    for key in ["listen/endpoints", "connect/endpoints"] {
        let Some(v) = cfg.get_json(key).ok().and_then(|j| serde_json::from_str::<serde_json::Value>(&j).ok()) else {
            continue;
        };
        // A list, or one list per mode.
        let list = match &v {
            serde_json::Value::Object(by_mode) => by_mode.get(&mode).cloned().unwrap_or_default(),
            other => other.clone(),
        };
        out.extend(list.as_array().into_iter().flatten().filter_map(|e| e.as_str().map(str::to_string)));
    }
    out
}

/// How a zenoh session is exposed, once [`check_exposure`] let it open.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Exposure {
    /// Every endpoint is on loopback: only this machine reaches the session.
    Loopback,
    /// Endpoints beyond loopback, all `tls/`, with mutual TLS and the access-control policy.
    Protected,
    /// Endpoints beyond loopback without that protection, accepted by `--insecure`: what the
    /// session lacks, for the warning.
    Insecure {
        /// The endpoints beyond loopback.
        exposed: Vec<String>,
        /// What is missing, in words.
        missing: Vec<String>,
    },
}

/// What `cfg` lacks to be reachable from other machines: every endpoint beyond loopback is
/// `tls/`, mutual TLS has a CA and a certificate (`apply_tls`), and access control is on with
/// `default_permission: "deny"` (`launch/zenoh/bridge.json5`).
fn missing_protection(cfg: &zenoh::Config, exposed: &[String]) -> Vec<String> {
    let json = |k: &str| cfg.get_json(k).unwrap_or_default();
    let set = |k: &str| !matches!(json(k).as_str(), "" | "null");
    let mut missing = Vec::new();
    let plain: Vec<&str> = exposed.iter().filter(|e| !e.starts_with("tls/")).map(String::as_str).collect();
    if !plain.is_empty() {
        missing.push(format!("tls/ endpoints (not {})", plain.join(", ")));
    }
    let tls = ["root_ca_certificate", "listen_certificate", "connect_certificate"]
        .iter()
        .all(|k| set(&format!("transport/link/tls/{k}")));
    if !(tls && json("transport/link/tls/enable_mtls") == "true") {
        missing.push("mutual TLS (--tls-dir)".into());
    }
    if !(json("access_control/enabled") == "true" && json("access_control/default_permission") == "\"deny\"") {
        missing.push("the access-control policy (--zenoh-config launch/zenoh/bridge.json5)".into());
    }
    missing
}

/// Checks that a session reaching beyond loopback has mutual TLS and the access-control policy.
///
/// A session whose endpoints are all on loopback ([`is_loopback_endpoint`]) is [`Exposure::Loopback`].
/// One with an endpoint beyond loopback needs `tls/` on each such endpoint, mutual TLS and
/// access control with default deny ([`Exposure::Protected`]); without them it is an error that
/// says what to do, unless `insecure`, which returns [`Exposure::Insecure`] for the caller to warn.
pub fn check_exposure(cfg: &zenoh::Config, insecure: bool) -> Result<Exposure> {
    let exposed: Vec<String> = endpoints(cfg).into_iter().filter(|e| !is_loopback_endpoint(e)).collect();
    if exposed.is_empty() {
        return Ok(Exposure::Loopback);
    }
    let missing = missing_protection(cfg, &exposed);
    if missing.is_empty() {
        return Ok(Exposure::Protected);
    }
    if insecure {
        return Ok(Exposure::Insecure { exposed, missing });
    }
    anyhow::bail!(
        "zenoh endpoint(s) {} reach beyond this machine, but the session lacks {}: anyone who reaches them \
         could read and steer the graph. Make certificates with `tct tls-certs --out DIR --san ADDRESS` \
         (every address the bridges are reached at), then give --tls-dir DIR, --zenoh-config \
         launch/zenoh/bridge.json5 and tls/ endpoints (docs/zenoh-security.md); or listen on 127.0.0.1 only; \
         or, on a network you trust, pass --insecure",
        exposed.join(", "),
        missing.join(", ")
    )
}

/// The warning of an [`Exposure::Insecure`] session (printed on every start).
pub fn insecure_warning(exposed: &[String], missing: &[String]) -> String {
    format!(
        "WARNING: --insecure: zenoh endpoint(s) {} reach beyond this machine without {}; anyone who reaches \
         them can read every topic of the graph and, in a graph across hosts, inject its inputs (motor \
         commands included). See docs/zenoh-security.md.",
        exposed.join(", "),
        missing.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tempdir() -> tempfile::TempDir {
        tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn generates_every_file_and_refuses_to_overwrite_them() {
        let tmp = tempdir();
        let dir = tmp.path().join("certs");
        let sans = vec!["10.0.0.2".to_string(), "brain-pc.local".to_string(), "localhost".to_string()];
        let written = generate(&dir, &sans, &[], false).unwrap_or_else(|e| panic!("{e:#}"));
        let names: Vec<_> =
            written.iter().map(|p| p.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string()).collect();
        assert_eq!(names, ["ca.pem", "ca-key.pem", "bridge.pem", "bridge-key.pem", "monitor.pem", "monitor-key.pem"]);
        for p in &written {
            let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let kind = if p.to_string_lossy().ends_with("-key.pem") { "PRIVATE KEY" } else { "CERTIFICATE" };
            assert!(text.starts_with(&format!("-----BEGIN {kind}-----")), "{}: {text}", p.display());
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt as _;
                let mode = std::fs::metadata(p).unwrap_or_else(|e| panic!("{e}")).permissions().mode() & 0o777;
                assert_eq!(mode == 0o600, kind == "PRIVATE KEY", "{}: mode {mode:o}", p.display());
            }
        }
        let before = std::fs::read(dir.join("bridge.pem")).unwrap_or_else(|e| panic!("{e}"));
        let err = generate(&dir, &sans, &[], false).err().map(|e| format!("{e:#}")).unwrap_or_default();
        assert!(err.contains("refusing to overwrite") && err.contains("ca.pem"), "{err}");
        assert_eq!(std::fs::read(dir.join("bridge.pem")).unwrap_or_else(|e| panic!("{e}")), before);
        // One file left over is enough to refuse.
        for p in &written[1..] {
            std::fs::remove_file(p).unwrap_or_else(|e| panic!("{e}"));
        }
        assert!(generate(&dir, &[], &[], false).is_err());
        let again = generate(&dir, &[], &[], true).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(again, written);
        assert_ne!(std::fs::read(dir.join("bridge.pem")).unwrap_or_else(|e| panic!("{e}")), before);
    }

    #[test]
    fn a_name_that_is_neither_an_address_nor_a_dns_name_is_refused() {
        let tmp = tempdir();
        for bad in ["", "two words", "brain_pc/x"] {
            assert!(generate(tmp.path(), &[bad.to_string()], &[], false).is_err(), "{bad:?}");
        }
        assert!(std::fs::read_dir(tmp.path()).map(|d| d.count()).unwrap_or(1) == 0, "nothing written");
    }

    #[test]
    fn a_tls_directory_holding_the_ca_key_is_warned_of() {
        let tmp = tempdir();
        generate(tmp.path(), &[], &[], false).unwrap_or_else(|e| panic!("{e:#}"));
        let w = ca_key_warning(tmp.path()).unwrap_or_default();
        assert!(w.contains("ca-key.pem") && w.contains("WARNING"), "{w}");
        std::fs::remove_file(tmp.path().join(CA_PRIVATE_KEY)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(ca_key_warning(tmp.path()), None);
    }

    #[test]
    fn apply_tls_sets_the_role_files_and_names_a_missing_one() {
        let tmp = tempdir();
        let mut cfg = zenoh::Config::default();
        let err = apply_tls(&mut cfg, &tmp.path().join("nowhere"), Role::Bridge).err().map(|e| e.to_string());
        assert!(err.as_deref().is_some_and(|e| e.contains("ca.pem is missing")), "{err:?}");

        generate(tmp.path(), &[], &[], false).unwrap_or_else(|e| panic!("{e:#}"));
        std::fs::remove_file(tmp.path().join("monitor-key.pem")).unwrap_or_else(|e| panic!("{e}"));
        let err = apply_tls(&mut cfg, tmp.path(), Role::Monitor).err().map(|e| e.to_string());
        assert!(err.as_deref().is_some_and(|e| e.contains("monitor-key.pem is missing")), "{err:?}");

        // The CA key is not needed where the sessions run.
        std::fs::remove_file(tmp.path().join("ca-key.pem")).unwrap_or_else(|e| panic!("{e}"));
        apply_tls(&mut cfg, tmp.path(), Role::Bridge).unwrap_or_else(|e| panic!("{e:#}"));
        let get = |k: &str| cfg.get_json(&format!("transport/link/tls/{k}")).unwrap_or_else(|e| panic!("{k}: {e}"));
        assert!(get("listen_certificate").ends_with("bridge.pem\""), "{}", get("listen_certificate"));
        assert!(get("connect_private_key").ends_with("bridge-key.pem\""), "{}", get("connect_private_key"));
        assert!(get("root_ca_certificate").ends_with("ca.pem\""), "{}", get("root_ca_certificate"));
        assert_eq!(get("enable_mtls"), "true");
    }

    #[test]
    fn certificates_out_of_date_or_of_another_ca_are_refused_by_name() {
        let (a, b) = (tempdir(), tempdir());
        let mut cfg = zenoh::Config::default();
        generate(a.path(), &[], &[], false).unwrap_or_else(|e| panic!("{e:#}"));
        generate(b.path(), &[], &[], false).unwrap_or_else(|e| panic!("{e:#}"));
        apply_tls(&mut cfg, a.path(), Role::Bridge).unwrap_or_else(|e| panic!("{e:#}"));
        // b's CA beside a's certificates: the classic mix-up of two `tct tls-certs` runs.
        std::fs::copy(b.path().join(CA_CERTIFICATE), a.path().join(CA_CERTIFICATE)).unwrap_or_else(|e| panic!("{e}"));
        for role in [Role::Bridge, Role::Monitor] {
            let e = format!("{:#}", apply_tls(&mut cfg, a.path(), role).expect_err("another CA"));
            assert!(e.contains(&format!("{}.pem: not signed by", role.name())) && e.contains("ca.pem"), "{e}");
        }
        // Expired, and not yet valid.
        let day: i64 = 24 * 3600;
        for (window, said) in [((-30 * day, -day), "expired on"), ((day, 30 * day), "not valid before")] {
            let d = tempdir();
            generate_valid(d.path(), &[], &[], false, window).unwrap_or_else(|e| panic!("{e:#}"));
            let e = format!("{:#}", apply_tls(&mut cfg, d.path(), Role::Bridge).expect_err("out of date"));
            assert!(e.contains(said) && e.contains("ca.pem") && e.contains("tct tls-certs --out"), "{e}");
        }
        // Not a certificate at all.
        std::fs::write(a.path().join("bridge.pem"), "hello").unwrap_or_else(|e| panic!("{e}"));
        let e = format!("{:#}", apply_tls(&mut cfg, a.path(), Role::Bridge).expect_err("garbage"));
        assert!(e.contains("bridge.pem: not a PEM certificate"), "{e}");
    }

    #[test]
    fn loopback_endpoints_are_told_from_the_rest() {
        for e in ["tcp/127.0.0.1:7447", "tls/127.9.0.1:1", "tcp/[::1]:7447", "tls/localhost:7447", "tcp/LOCALHOST:1"] {
            assert!(is_loopback_endpoint(e), "{e}");
        }
        for e in [
            "tcp/0.0.0.0:7447",
            "tcp/[::]:0",
            "tls/10.0.0.2:7447",
            "tcp/robot.local:7447",
            "tcp/localhost.evil.com:1",
            "127.0.0.1:7447",
            "tcp/[::ffff:10.0.0.1]:1",
        ] {
            assert!(!is_loopback_endpoint(e), "{e}");
        }
        assert!(is_loopback_endpoint("tcp/127.0.0.1:7447?iface=lo#so_rcvbuf=1"));
    }

    fn cfg(json5: &str) -> zenoh::Config {
        zenoh::Config::from_json5(json5).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn a_session_beyond_loopback_needs_tls_and_the_policy_or_insecure() {
        let local = cfg(r#"{ mode: "peer", listen: { endpoints: ["tcp/127.0.0.1:7447"] } }"#);
        assert_eq!(check_exposure(&local, false).ok(), Some(Exposure::Loopback));
        // zenoh's own peer default listens on every interface.
        let default = zenoh::Config::default();
        let err = check_exposure(&default, false).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("tcp/[::]:0") && err.contains("--insecure") && err.contains("tct tls-certs"), "{err}");
        let open = cfg(r#"{ mode: "peer", connect: { endpoints: ["tcp/10.0.0.1:7447"] } }"#);
        let err = check_exposure(&open, false).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("tls/ endpoints") && err.contains("mutual TLS") && err.contains("bridge.json5"), "{err}");
        assert!(matches!(check_exposure(&open, true), Ok(Exposure::Insecure { .. })));

        let tmp = tempdir();
        generate(tmp.path(), &[], &[], false).unwrap_or_else(|e| panic!("{e:#}"));
        let policy = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/zenoh/bridge.json5");
        let mut secure = zenoh::Config::from_file(&policy).unwrap_or_else(|e| panic!("{e}"));
        secure.insert_json5("listen/endpoints", r#"["tls/0.0.0.0:7447"]"#).unwrap_or_else(|e| panic!("{e}"));
        // The policy alone is not enough, nor TLS alone.
        assert!(check_exposure(&secure, false).is_err());
        apply_tls(&mut secure, tmp.path(), Role::Bridge).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(check_exposure(&secure, false).ok(), Some(Exposure::Protected));
        let mut plain = secure.clone();
        plain.insert_json5("connect/endpoints", r#"["tcp/10.0.0.1:7447"]"#).unwrap_or_else(|e| panic!("{e}"));
        assert!(check_exposure(&plain, false).is_err());
        let mut tls_only = zenoh::Config::default();
        tls_only.insert_json5("listen/endpoints", r#"["tls/0.0.0.0:7447"]"#).unwrap_or_else(|e| panic!("{e}"));
        apply_tls(&mut tls_only, tmp.path(), Role::Bridge).unwrap_or_else(|e| panic!("{e:#}"));
        let err = check_exposure(&tls_only, false).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("access-control policy") && !err.contains("mutual TLS"), "{err}");
    }

    #[test]
    fn per_host_certificates_are_written_and_chosen_by_the_host() {
        let tmp = tempdir();
        let hosts = vec!["robot".to_string(), "pc".to_string(), "robot".to_string()];
        let written = generate(tmp.path(), &[], &hosts, false).unwrap_or_else(|e| panic!("{e:#}"));
        let names: Vec<_> =
            written.iter().map(|p| p.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string()).collect();
        assert_eq!(names[6..], ["bridge-robot.pem", "bridge-robot-key.pem", "bridge-pc.pem", "bridge-pc-key.pem"]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            let mode = |p: PathBuf| std::fs::metadata(p).map(|m| m.permissions().mode() & 0o777).unwrap_or(0);
            assert_eq!(mode(host_private_key(tmp.path(), "pc")), 0o600);
            assert_eq!(mode(host_certificate(tmp.path(), "pc")), 0o644);
        }
        // Refuses to overwrite a host's files too, unless --force.
        std::fs::remove_file(tmp.path().join("ca.pem")).unwrap_or_else(|e| panic!("{e}"));
        let err = generate(tmp.path(), &[], &hosts, false).err().map(|e| format!("{e:#}")).unwrap_or_default();
        assert!(err.contains("bridge-pc-key.pem"), "{err}");
        assert!(generate(tmp.path(), &[], &hosts, true).is_ok());
        assert!(generate(&tmp.path().join("x"), &[], &["a/b".to_string()], false).is_err());
        // The host's own certificate where there is one, the shared one on a graph of one host.
        let mut cfg = zenoh::Config::default();
        let graph = ["robot".to_string(), "pc".to_string()];
        assert!(apply_bridge_tls(&mut cfg, tmp.path(), "pc", &graph, false).unwrap_or_else(|e| panic!("{e:#}")));
        let cert = cfg.get_json("transport/link/tls/connect_certificate").unwrap_or_default();
        assert!(cert.ends_with("bridge-pc.pem\""), "{cert}");
        let alone = ["lab".to_string()];
        assert!(!apply_bridge_tls(&mut cfg, tmp.path(), "lab", &alone, false).unwrap_or_else(|e| panic!("{e:#}")));
        let cert = cfg.get_json("transport/link/tls/connect_certificate").unwrap_or_default();
        assert!(cert.ends_with("/bridge.pem\""), "{cert}");
    }

    /// A host of a graph across hosts needs its own certificate: with only the shared pair it is
    /// refused, naming the file it expected and how to make it, unless it opts into the shared
    /// one. Each machine needs only ca.pem and its own pair.
    #[test]
    fn across_hosts_a_bridge_without_its_own_certificate_is_refused_unless_told() {
        let tmp = tempdir();
        let graph = ["robot".to_string(), "pc".to_string()];
        generate(tmp.path(), &[], &graph, false).unwrap_or_else(|e| panic!("{e:#}"));
        // The robot's machine as the README deploys it: ca.pem and bridge-robot*.pem only.
        for f in ["ca-key.pem", "bridge.pem", "bridge-key.pem", "monitor.pem", "monitor-key.pem"] {
            std::fs::remove_file(tmp.path().join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        }
        for f in [host_certificate(tmp.path(), "pc"), host_private_key(tmp.path(), "pc")] {
            std::fs::remove_file(f).unwrap_or_else(|e| panic!("{e}"));
        }
        let mut cfg = zenoh::Config::default();
        assert!(apply_bridge_tls(&mut cfg, tmp.path(), "robot", &graph, false).unwrap_or_else(|e| panic!("{e:#}")));
        // The PC's pair is not there: refused, naming it.
        let err = apply_bridge_tls(&mut cfg, tmp.path(), "pc", &graph, false).err().map(|e| e.to_string());
        let err = err.unwrap_or_default();
        assert!(err.contains("bridge-pc.pem is missing"), "{err}");
        assert!(err.contains("tct tls-certs --out") && err.contains("--host robot --host pc"), "{err}");
        assert!(err.contains("--shared-bridge-certificate"), "{err}");

        // Only the shared pair (and the CA): refused across hosts, taken when told or alone.
        let shared = tempdir();
        generate(shared.path(), &[], &[], false).unwrap_or_else(|e| panic!("{e:#}"));
        let err = apply_bridge_tls(&mut cfg, shared.path(), "robot", &graph, false).err().map(|e| e.to_string());
        assert!(err.as_deref().is_some_and(|e| e.contains("bridge-robot.pem is missing")), "{err:?}");
        assert!(!apply_bridge_tls(&mut cfg, shared.path(), "robot", &graph, true).unwrap_or_else(|e| panic!("{e:#}")));
        let cert = cfg.get_json("transport/link/tls/connect_certificate").unwrap_or_default();
        assert!(cert.ends_with("/bridge.pem\""), "{cert}");
        let alone = ["robot".to_string()];
        assert!(!apply_bridge_tls(&mut cfg, shared.path(), "robot", &alone, false).unwrap_or_else(|e| panic!("{e:#}")));
        let warning = shared_certificate_warning("robot", &graph);
        assert!(warning.contains("tct tls-certs --host robot --host pc"), "{warning}");
    }

    #[test]
    fn bind_hosts_denies_each_input_but_from_its_producer_and_needs_the_policy() {
        let hosts = vec!["robot".to_string(), "pc".to_string()];
        let imports = vec![("motor".to_string(), "pc".to_string())];
        let mut none = zenoh::Config::default();
        let err = bind_hosts(&mut none, "r", &hosts, &imports).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("no access control"), "{err}");
        let policy = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/zenoh/bridge.json5");
        let mut cfg = zenoh::Config::from_file(&policy).unwrap_or_else(|e| panic!("{e}"));
        assert!(bind_hosts(&mut cfg.clone(), "r", &hosts, &[("motor".into(), "lab".into())]).is_err());
        bind_hosts(&mut cfg, "r", &hosts, &imports).unwrap_or_else(|e| panic!("{e:#}"));
        let acl: serde_json::Value =
            serde_json::from_str(&cfg.get_json("access_control").unwrap_or_default()).unwrap_or_else(|e| panic!("{e}"));
        let find = |field: &str, id: &str| {
            acl[field].as_array().into_iter().flatten().find(|x| x["id"] == id).cloned().unwrap_or_default()
        };
        assert_eq!(find("subjects", "host-robot")["cert_common_names"], serde_json::json!(["tct-bridge-robot"]));
        // The robot's certificate may not put motor commands nor hold the PC's ready token.
        assert_eq!(find("rules", "deny-inputs-host-robot")["key_exprs"], serde_json::json!(["tct/r/motor"]));
        assert_eq!(find("rules", "deny-ready-host-robot")["key_exprs"], serde_json::json!(["tct/r/ready/pc"]));
        assert_eq!(find("rules", "deny-status-host-robot")["key_exprs"], serde_json::json!(["tct/r/bridge/pc"]));
        let robot_rules = find("policies", "host-robot")["rules"].clone();
        for r in ["bridge-all", "deny-inputs-host-robot", "deny-ready-host-robot"] {
            assert!(robot_rules.as_array().is_some_and(|a| a.contains(&serde_json::json!(r))), "{r}: {robot_rules}");
        }
        // The PC's may: it has no deny rule on its inputs, only on the robot's token and status.
        assert!(
            find("rules", "deny-inputs-host-pc").is_null()
                || find("rules", "deny-inputs-host-pc") == serde_json::Value::default()
        );
        assert_eq!(find("rules", "deny-ready-host-pc")["key_exprs"], serde_json::json!(["tct/r/ready/robot"]));
        // The shared certificate may do none of it, nor refuse anything.
        let shared = find("policies", "bridges")["rules"].clone();
        for r in ["deny-inputs-shared", "deny-refusals-shared", "deny-tokens-shared"] {
            assert!(shared.as_array().is_some_and(|a| a.contains(&serde_json::json!(r))), "{r}: {shared}");
        }
        // zenoh takes the result.
        assert!(zenoh::Config::from_json5(&format!("{{ access_control: {} }}", acl)).is_ok());
    }
}
