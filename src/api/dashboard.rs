//! The dashboard: static assets embedded in the binary, served at `/`. It uses only the
//! public API from the browser.
//!
//! `/` is a single-page app with hash routing (`#/`, `#/jobs/{id}`, `#/jobs/{id}/best`,
//! `#/jobs/{id}/trials/{t}`, `#/compare?jobs=1,2`), so the server needs only the page itself
//! and the files under `/assets/`. The page links every asset with `?v=<content hash>`, which
//! lets those URLs be cached for a year while a new binary still loads new files at once.

use std::sync::OnceLock;

use axum::Router;
use axum::extract::{Path, RawQuery};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;

use super::error::ApiError;
use super::state::AppState;

/// One embedded file.
struct Asset {
    /// Path under `/assets/`.
    path: &'static str,
    /// `Content-Type` header.
    content_type: &'static str,
    /// The bytes.
    body: &'static [u8],
}

const JAVASCRIPT: &str = "text/javascript; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";

/// An embedded file of `dashboard/`.
macro_rules! asset {
    ($path:literal, $content_type:expr) => {
        Asset {
            path: $path,
            content_type: $content_type,
            body: include_bytes!(concat!("../../dashboard/", $path)),
        }
    };
}

/// Every file under `/assets/`.
static ASSETS: &[Asset] = &[
    asset!("app.css", CSS),
    asset!("util.js", JAVASCRIPT),
    asset!("charts.js", JAVASCRIPT),
    asset!("leg.js", JAVASCRIPT),
    asset!("pages.js", JAVASCRIPT),
    asset!("pareto.js", JAVASCRIPT),
    asset!("app.js", JAVASCRIPT),
    asset!("favicon.svg", "image/svg+xml"),
    asset!("vendor/uPlot.iife.min.js", JAVASCRIPT),
    asset!("vendor/uPlot.min.css", CSS),
    asset!("vendor/LICENSE-uPlot.txt", "text/plain; charset=utf-8"),
];

/// The page, with `{{version}}` where the asset version goes.
const INDEX_TEMPLATE: &str = include_str!("../../dashboard/index.html");

/// The page may load scripts, styles, images and data from this origin only; nothing inline
/// runs, so even a string that escaped escaping could not execute. uPlot positions its
/// elements through `element.style`, which a CSP does not restrict.
const CONTENT_SECURITY_POLICY: &str = "default-src 'none'; script-src 'self'; style-src 'self'; \
     img-src 'self' data:; connect-src 'self'; base-uri 'none'; form-action 'none'; \
     frame-ancestors 'none'";

/// Routes of the dashboard's pages and assets.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/", get(index))
        .route("/assets/{*path}", get(asset))
}

/// FNV-1a over every asset and the page: changes whenever any file does.
fn version() -> &'static str {
    static VERSION: OnceLock<String> = OnceLock::new();
    VERSION.get_or_init(|| {
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        let files = ASSETS
            .iter()
            .map(|a| a.body)
            .chain([INDEX_TEMPLATE.as_bytes()]);
        for bytes in files {
            for &byte in bytes {
                hash ^= u64::from(byte);
                hash = hash.wrapping_mul(0x0100_0000_01b3);
            }
        }
        format!("{:012x}", hash & 0xffff_ffff_ffff)
    })
}

fn index_page() -> &'static str {
    static PAGE: OnceLock<String> = OnceLock::new();
    PAGE.get_or_init(|| INDEX_TEMPLATE.replace("{{version}}", version()))
}

/// Headers every dashboard response carries.
fn security_headers(headers: &mut HeaderMap) {
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CONTENT_SECURITY_POLICY),
    );
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
}

/// `GET /`: the single page. Never cached, so a new binary's asset version is seen at once.
async fn index() -> Response {
    let mut response = (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        index_page(),
    )
        .into_response();
    security_headers(response.headers_mut());
    response
}

/// `GET /assets/{path}`: an embedded file. With the current `?v=` it is immutable; without,
/// it may be cached briefly and revalidated by its ETag.
async fn asset(
    Path(path): Path<String>,
    RawQuery(query): RawQuery,
    request_headers: HeaderMap,
) -> Result<Response, ApiError> {
    let asset = ASSETS
        .iter()
        .find(|a| a.path == path)
        .ok_or_else(|| ApiError::NotFound(format!("no dashboard asset {path:?}")))?;
    let etag = format!("\"{}\"", version());
    let versioned = query
        .as_deref()
        .is_some_and(|q| q.split('&').any(|pair| pair == format!("v={}", version())));
    let cache_control = if versioned {
        "public, max-age=31536000, immutable"
    } else {
        "public, max-age=300"
    };
    let not_modified = request_headers
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|tags| tags.split(',').any(|tag| tag.trim() == etag));
    let mut response = if not_modified {
        StatusCode::NOT_MODIFIED.into_response()
    } else {
        ([(header::CONTENT_TYPE, asset.content_type)], asset.body).into_response()
    };
    let headers = response.headers_mut();
    headers.insert(
        header::CACHE_CONTROL,
        HeaderValue::from_static(cache_control),
    );
    if let Ok(value) = HeaderValue::from_str(&etag) {
        headers.insert(header::ETAG, value);
    }
    security_headers(headers);
    Ok(response)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_links_every_script_and_style_with_the_current_version() {
        let page = index_page();
        assert!(!page.contains("{{version}}"));
        for asset in ASSETS.iter().filter(|a| !a.path.ends_with(".txt")) {
            let link = format!("/assets/{}?v={}", asset.path, version());
            assert!(page.contains(&link), "index.html does not link {link}");
        }
    }

    #[test]
    fn the_page_has_no_inline_script_or_style() {
        let page = index_page();
        assert!(!page.contains("<script>"), "inline script in index.html");
        assert!(!page.contains("<style"), "inline style in index.html");
        assert!(!page.contains(" style="), "style attribute in index.html");
        let handler = page.split(" on").skip(1).any(|rest| {
            let name: String = rest.chars().take_while(char::is_ascii_alphabetic).collect();
            !name.is_empty() && rest[name.len()..].starts_with('=')
        });
        assert!(!handler, "inline event handler in index.html");
    }
}
