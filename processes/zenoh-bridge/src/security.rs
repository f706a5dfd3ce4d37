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

/// Writes a new CA (`ca.pem`, `ca-key.pem`) and, signed by it, a certificate and key per role
/// (`bridge.pem`, `bridge-key.pem`, `monitor.pem`, `monitor-key.pem`) into `dir`, creating it.
///
/// Each role's certificate is good for both ends of a link (serverAuth and clientAuth) and names
/// `sans` (IP addresses as IP SANs, anything else as DNS names) plus `localhost` and `127.0.0.1`:
/// a session connecting to `tls/HOST:PORT` checks that HOST is among them. Private keys are
/// written with mode 0600. Existing files are an error unless `force`. Returns the paths written.
pub fn generate(dir: &Path, sans: &[String], force: bool) -> Result<Vec<PathBuf>> {
    let sans = subject_alt_names(sans)?;
    let mut files = vec![(dir.join(CA_CERTIFICATE), false), (dir.join(CA_PRIVATE_KEY), true)];
    for role in Role::ALL {
        files.push((role.certificate(dir), false));
        files.push((role.private_key(dir), true));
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

    let now = rcgen::date_time_ymd(1970, 1, 1)
        + SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).context("the system clock is before 1970")?;
    let params = |cn: &str| {
        let mut p = CertificateParams::default();
        p.distinguished_name = DistinguishedName::new();
        p.distinguished_name.push(DnType::OrganizationName, ORGANISATION);
        p.distinguished_name.push(DnType::CommonName, cn);
        p.not_before = now - CLOCK_SKEW;
        p.not_after = now + VALIDITY;
        p.use_authority_key_identifier_extension = true;
        p
    };
    fn sign_err(what: &'static str) -> impl Fn(rcgen::Error) -> anyhow::Error {
        move |e| anyhow::anyhow!("making the {what} certificate: {e}")
    }

    let ca_key = KeyPair::generate().map_err(sign_err("CA"))?;
    let mut ca_params = params("tct-ca");
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca_params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let ca_cert = ca_params.self_signed(&ca_key).map_err(sign_err("CA"))?;
    let mut contents = vec![ca_cert.pem(), ca_key.serialize_pem()];
    let issuer = Issuer::new(ca_params, ca_key);
    for role in Role::ALL {
        let key = KeyPair::generate().map_err(sign_err(role.name()))?;
        let mut p = params(role.common_name());
        p.subject_alt_names = sans.clone();
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth];
        let cert = p.signed_by(&key, &issuer).map_err(sign_err(role.name()))?;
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
    let ca = file(dir.join(CA_CERTIFICATE))?;
    let cert = file(role.certificate(dir))?;
    let key = file(role.private_key(dir))?;
    for (k, v) in [
        ("root_ca_certificate", &ca),
        ("listen_certificate", &cert),
        ("listen_private_key", &key),
        ("connect_certificate", &cert),
        ("connect_private_key", &key),
        ("enable_mtls", &"true".to_string()),
    ] {
        let k = format!("transport/link/tls/{k}");
        cfg.insert_json5(&k, v).map_err(|e| anyhow::anyhow!("zenoh config {k} = {v}: {e}"))?;
    }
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
        let written = generate(&dir, &sans, false).unwrap_or_else(|e| panic!("{e:#}"));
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
        let err = generate(&dir, &sans, false).err().map(|e| format!("{e:#}")).unwrap_or_default();
        assert!(err.contains("refusing to overwrite") && err.contains("ca.pem"), "{err}");
        assert_eq!(std::fs::read(dir.join("bridge.pem")).unwrap_or_else(|e| panic!("{e}")), before);
        // One file left over is enough to refuse.
        for p in &written[1..] {
            std::fs::remove_file(p).unwrap_or_else(|e| panic!("{e}"));
        }
        assert!(generate(&dir, &[], false).is_err());
        let again = generate(&dir, &[], true).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(again, written);
        assert_ne!(std::fs::read(dir.join("bridge.pem")).unwrap_or_else(|e| panic!("{e}")), before);
    }

    #[test]
    fn a_name_that_is_neither_an_address_nor_a_dns_name_is_refused() {
        let tmp = tempdir();
        for bad in ["", "two words", "brain_pc/x"] {
            assert!(generate(tmp.path(), &[bad.to_string()], false).is_err(), "{bad:?}");
        }
        assert!(std::fs::read_dir(tmp.path()).map(|d| d.count()).unwrap_or(1) == 0, "nothing written");
    }

    #[test]
    fn apply_tls_sets_the_role_files_and_names_a_missing_one() {
        let tmp = tempdir();
        let mut cfg = zenoh::Config::default();
        let err = apply_tls(&mut cfg, &tmp.path().join("nowhere"), Role::Bridge).err().map(|e| e.to_string());
        assert!(err.as_deref().is_some_and(|e| e.contains("ca.pem is missing")), "{err:?}");

        generate(tmp.path(), &[], false).unwrap_or_else(|e| panic!("{e:#}"));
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
        generate(tmp.path(), &[], false).unwrap_or_else(|e| panic!("{e:#}"));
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
}
