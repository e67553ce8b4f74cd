//! Refusals before any handler runs: a `Host` that is not this loopback server's (DNS
//! rebinding), writes from another site (CSRF), and write bodies that are not JSON.
//!
//! A browser lets any web page send a "simple" request — a form POST, or a `fetch` with a
//! `text/plain` body — to any address, `localhost` included, without asking the server
//! first. Such a request carries `Origin` (and, in current browsers, `Sec-Fetch-Site`), so
//! a write whose origin is not the server's own nor one allowed by `--cors-origin` is
//! refused, and a body must be `application/json`, which a page can send cross-site only
//! after a CORS preflight that this server answers only for `--cors-origin`s.

use std::net::IpAddr;
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::{ApiError, is_json};

/// What the guard allows.
#[derive(Debug, Clone)]
pub(crate) struct Guard {
    /// The server listens on a loopback address only: `Host` must be a loopback name.
    pub loopback_only: bool,
    /// Origins allowed to write besides the server's own (lowercase); `*` allows any.
    pub origins: Arc<[String]>,
}

impl Guard {
    fn origin_allowed(&self, origin: &str, host: Option<&str>) -> bool {
        let origin = origin.to_ascii_lowercase();
        if self.origins.iter().any(|o| o == "*" || *o == origin) {
            return true;
        }
        // The server's own origin: the page was served by this host.
        host.is_some_and(|host| {
            let host = host.to_ascii_lowercase();
            origin == format!("http://{host}") || origin == format!("https://{host}")
        })
    }

    fn listed(&self, origin: Option<&str>) -> bool {
        origin.is_some_and(|origin| {
            let origin = origin.to_ascii_lowercase();
            self.origins.iter().any(|o| o == "*" || *o == origin)
        })
    }

    /// Why `request` must be refused, if it must.
    pub(crate) fn check(&self, method: &Method, headers: &HeaderMap) -> Result<(), ApiError> {
        let text = |name: header::HeaderName| headers.get(name).and_then(|v| v.to_str().ok());
        let host = text(header::HOST);
        if self.loopback_only
            && let Some(host) = host
            && !is_loopback_host(host)
        {
            return Err(ApiError::Forbidden(format!(
                "this server listens on a loopback address and answers only to a loopback Host \
                 (localhost, 127.0.0.1, [::1]), got Host {host:?}"
            )));
        }
        if matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS) {
            return Ok(());
        }
        let origin = text(header::ORIGIN);
        if text(header::HeaderName::from_static("sec-fetch-site"))
            .is_some_and(|site| site.eq_ignore_ascii_case("cross-site"))
            && !self.listed(origin)
        {
            return Err(ApiError::Forbidden(
                "cross-site writes are refused (Sec-Fetch-Site: cross-site); allow an origin \
                 with serve --cors-origin"
                    .to_string(),
            ));
        }
        if let Some(origin) = origin
            && !self.origin_allowed(origin, host)
        {
            return Err(ApiError::Forbidden(format!(
                "writes from origin {origin:?} are refused: it is neither this server's nor a \
                 --cors-origin"
            )));
        }
        let content_type = text(header::CONTENT_TYPE);
        let has_body = headers.contains_key(header::TRANSFER_ENCODING)
            || text(header::CONTENT_LENGTH).is_some_and(|n| n.trim() != "0");
        match content_type {
            Some(kind) if !is_json(kind) => Err(ApiError::UnsupportedMediaType(format!(
                "a request body must be Content-Type: application/json, got {kind:?}"
            ))),
            None if has_body => Err(ApiError::UnsupportedMediaType(
                "a request body must be sent with Content-Type: application/json".to_string(),
            )),
            _ => Ok(()),
        }
    }
}

/// `localhost`, a name under `.localhost`, or a loopback address, with or without a port.
pub(crate) fn is_loopback_host(host: &str) -> bool {
    let name = if let Some(rest) = host.strip_prefix('[') {
        // [IPv6]:port
        match rest.split_once(']') {
            Some((address, tail)) if tail.is_empty() || tail.starts_with(':') => address,
            _ => return false,
        }
    } else {
        match host.rsplit_once(':') {
            Some((name, port)) if port.chars().all(|c| c.is_ascii_digit()) => name,
            Some(_) => return false,
            None => host,
        }
    };
    let name = name.trim_end_matches('.').to_ascii_lowercase();
    name == "localhost"
        || name.ends_with(".localhost")
        || name.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The middleware form of [`Guard::check`].
pub(crate) async fn guard(State(guard): State<Guard>, request: Request, next: Next) -> Response {
    match guard.check(request.method(), request.headers()) {
        Ok(()) => next.run(request).await,
        Err(error) => error.into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_hosts_are_names_and_addresses_of_this_machine_only() {
        for host in [
            "localhost",
            "localhost:8080",
            "LOCALHOST.",
            "app.localhost:1",
            "127.0.0.1",
            "127.1.2.3:80",
            "[::1]",
            "[::1]:8080",
        ] {
            assert!(is_loopback_host(host), "{host} is loopback");
        }
        for host in [
            "evil.example",
            "evil.example:8080",
            "localhost.evil.example",
            "10.0.0.1:8080",
            "[::2]:80",
            "[::1]x",
            "localhost:80a",
            "",
        ] {
            assert!(!is_loopback_host(host), "{host} is not loopback");
        }
    }
}
