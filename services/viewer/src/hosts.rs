//! Which `Host` and `Origin` headers the server answers. A browser names in `Host` what
//! it was pointed at and in `Origin` the page a request comes from. Refusing any name
//! but our own address keeps a web page elsewhere from reading the match through a DNS
//! name that it points at us (DNS rebinding); refusing foreign origins keeps another
//! page from opening the stream, since a WebSocket is not bound by the same-origin rule.
//! IP literals are safe to accept: no other site can make a browser send them.

use std::net::{IpAddr, Ipv6Addr, SocketAddr};

/// A `Host` value (or an `allowed_hosts` entry): its name in lower case (an IPv6
/// address in brackets, as in a URL) and its port when one is given.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HostPort {
    /// The DNS name or IP literal.
    pub name: String,
    /// The port, when the value names one.
    pub port: Option<u16>,
}

impl HostPort {
    /// `text` as `name` or `name:port`; `None` unless the name is a DNS name, an IPv4
    /// address or a bracketed IPv6 address and the port is 1..=65535.
    pub fn parse(text: &str) -> Option<Self> {
        let text = text.to_ascii_lowercase();
        let (name, port) = if text.starts_with('[') {
            let end = text.find(']')?;
            let (name, rest) = text.split_at(end + 1);
            name[1..end].parse::<Ipv6Addr>().ok()?;
            let port = match rest {
                "" => None,
                rest => Some(rest.strip_prefix(':')?),
            };
            (name.to_owned(), port)
        } else {
            match text.rsplit_once(':') {
                Some((name, port)) => (name.to_owned(), Some(port)),
                None => (text.clone(), None),
            }
        };
        let port = match port {
            None => None,
            Some(port) => {
                if !port.bytes().all(|b| b.is_ascii_digit()) {
                    return None;
                }
                Some(port.parse::<u16>().ok().filter(|&p| p != 0)?)
            }
        };
        let valid_name = name.starts_with('[')
            || (name.len() <= 253
                && name.split('.').all(|label| {
                    !label.is_empty()
                        && label.len() <= 63
                        && label
                            .bytes()
                            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
                }));
        valid_name.then_some(Self { name, port })
    }

    /// The name as an IP address, when it is an IP literal.
    fn ip(&self) -> Option<IpAddr> {
        match self.name.strip_prefix('[') {
            Some(v6) => v6.strip_suffix(']')?.parse().ok(),
            None => self.name.parse().ok(),
        }
    }
}

/// The names the server answers to: `localhost` and loopback addresses, the address it
/// listens on (any IP literal when that is 0.0.0.0 or `[::]`), all with its port, and
/// the names configured for it.
#[derive(Clone, Debug)]
pub struct Hosts {
    listen: SocketAddr,
    allowed: Vec<(String, u16)>,
}

impl Hosts {
    /// For a server bound to `listen`; an `allowed` entry without a port means with
    /// `listen`'s port.
    pub fn new(listen: SocketAddr, allowed: &[HostPort]) -> Self {
        let allowed = allowed
            .iter()
            .map(|host| (host.name.clone(), host.port.unwrap_or(listen.port())))
            .collect();
        Self { listen, allowed }
    }

    /// Whether a request's `Host` header names this server.
    pub fn accepts_host(&self, host: &str) -> bool {
        let Some(host) = HostPort::parse(host) else {
            return false;
        };
        // A browser leaves out the port of `http://name/`.
        let port = host.port.unwrap_or(80);
        if self
            .allowed
            .iter()
            .any(|(n, p)| *n == host.name && *p == port)
        {
            return true;
        }
        if port != self.listen.port() {
            return false;
        }
        match host.ip() {
            Some(ip) => {
                let ip = ip.to_canonical();
                ip.is_loopback()
                    || ip == self.listen.ip().to_canonical()
                    || self.listen.ip().is_unspecified()
            }
            None => host.name == "localhost",
        }
    }

    /// Whether a request's `Origin` header names a page this server served.
    pub fn accepts_origin(&self, origin: &str) -> bool {
        origin
            .strip_prefix("http://")
            .is_some_and(|host| self.accepts_host(host))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hosts(listen: &str, allowed: &[&str]) -> Hosts {
        let allowed: Vec<HostPort> = allowed
            .iter()
            .map(|a| HostPort::parse(a).expect("entry"))
            .collect();
        Hosts::new(listen.parse().expect("address"), &allowed)
    }

    #[test]
    fn host_values_parse_with_and_without_a_port() {
        let parsed = |text| HostPort::parse(text).map(|h| (h.name, h.port));
        assert_eq!(
            parsed("Team-PC.local:8060"),
            Some(("team-pc.local".into(), Some(8060)))
        );
        assert_eq!(parsed("localhost"), Some(("localhost".into(), None)));
        assert_eq!(parsed("[::1]:8060"), Some(("[::1]".into(), Some(8060))));
        assert_eq!(parsed("[::1]"), Some(("[::1]".into(), None)));
        for bad in [
            "",
            ":8060",
            "host:",
            "host:0",
            "host:65536",
            "host:+1",
            "::1",
            "[::1",
            "[x]:1",
            "[::1]8060",
            "a..b",
            "http://host",
            "host/path",
            "a b",
            "host:80:80",
        ] {
            assert_eq!(parsed(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn loopback_names_our_address_and_literal_ips_are_accepted() {
        let loopback = hosts("127.0.0.1:8060", &[]);
        for good in [
            "127.0.0.1:8060",
            "localhost:8060",
            "LOCALHOST:8060",
            "[::1]:8060",
        ] {
            assert!(loopback.accepts_host(good), "{good}");
        }
        for bad in [
            "127.0.0.1:8061",
            "127.0.0.1",
            "localhost",
            "evil.example:8060",
            "10.0.0.5:8060",
            "localhost.:8060",
            "",
        ] {
            assert!(!loopback.accepts_host(bad), "{bad}");
        }
        let one = hosts("10.0.0.5:8060", &[]);
        assert!(one.accepts_host("10.0.0.5:8060") && one.accepts_host("localhost:8060"));
        assert!(!one.accepts_host("10.0.0.6:8060"));
        let any = hosts("0.0.0.0:8060", &[]);
        assert!(any.accepts_host("10.0.0.6:8060") && any.accepts_host("[fe80::1]:8060"));
        assert!(!any.accepts_host("team-pc.local:8060") && !any.accepts_host("10.0.0.6:80"));
    }

    #[test]
    fn configured_names_are_accepted_with_their_port() {
        let named = hosts("0.0.0.0:8060", &["team-pc.local", "viewer.lan:80"]);
        assert!(named.accepts_host("team-pc.local:8060"));
        assert!(!named.accepts_host("team-pc.local:8061"));
        assert!(named.accepts_host("viewer.lan") && named.accepts_host("viewer.lan:80"));
        assert!(!named.accepts_host("viewer.lan:8060"));
        assert!(named.accepts_origin("http://team-pc.local:8060"));
    }

    #[test]
    fn origins_must_be_a_page_of_ours() {
        let loopback = hosts("127.0.0.1:8060", &[]);
        assert!(loopback.accepts_origin("http://127.0.0.1:8060"));
        assert!(loopback.accepts_origin("http://localhost:8060"));
        for bad in [
            "null",
            "http://evil.example",
            "http://evil.example:8060",
            "https://127.0.0.1:8060",
            "http://127.0.0.1:8060/page",
            "http://127.0.0.1:9000",
            "127.0.0.1:8060",
        ] {
            assert!(!loopback.accepts_origin(bad), "{bad}");
        }
    }
}
