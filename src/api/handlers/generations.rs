//! `GET /jobs/{id}/generations.csv`: every generation row, streamed in keyset pages through
//! a channel of two pages.

use axum::body::{Body, Bytes};
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};

use super::job_row;
use crate::api::error::ApiError;
use crate::api::state::AppState;
use crate::store::GenerationRow;

/// Rows per page of a CSV download: the most a download holds in memory at once (with
/// the page being sent).
const CSV_PAGE_ROWS: u32 = 2_000;

/// Every generation row of every trial, as CSV (one column per free gene of the best genome).
#[utoipa::path(get, path = "/jobs/{id}/generations.csv", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, content_type = "text/csv", body = String), (status = 404, body = crate::api::error::ErrorBody)))]
pub async fn generations_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    // Shed before any read: a refused download should cost next to nothing.
    let permit = state.downloads.take()?;
    let job = job_row(&state, &id).await?;
    let spec = state.spec(&job)?;
    let mut header: Vec<String> = [
        "trial",
        "generation",
        "best_fitness",
        "mean_fitness",
        "worst_fitness",
        "diversity",
        "mode",
        "p_c",
        "p_m",
        "sigma",
        "evaluations",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    header.extend(
        spec.problem
            .free_names()
            .iter()
            .map(|g| format!("best_{g}")),
    );
    let first = csv_bytes(Some(&header), &[])
        .map_err(|e| ApiError::Internal(format!("writing CSV: {e}")))?;
    // The rows stream from the database a page at a time through a channel of two pages: a
    // slow client holds back the reads instead of filling memory.
    let (sender, receiver) = tokio::sync::mpsc::channel::<Result<Bytes, std::io::Error>>(2);
    let store = state.store.clone();
    let job_id = job.id;
    tokio::spawn(async move {
        let _permit = permit;
        if sender.send(Ok(first)).await.is_err() {
            return;
        }
        let mut after = None;
        loop {
            let page = match store.generations_page(job_id, after, CSV_PAGE_ROWS).await {
                Ok(page) => page,
                Err(error) => {
                    tracing::error!(job_id, %error, "reading generations for a CSV download");
                    let _ = sender
                        .send(Err(std::io::Error::other("storage failure")))
                        .await;
                    return;
                }
            };
            let Some(last) = page.last() else {
                return;
            };
            after = Some((last.trial, last.record.generation));
            let full = page.len() == CSV_PAGE_ROWS as usize;
            let bytes = tokio::task::spawn_blocking(move || csv_bytes(None, &page)).await;
            let bytes = match bytes {
                Ok(Ok(bytes)) => Ok(bytes),
                Ok(Err(error)) => Err(std::io::Error::other(error.to_string())),
                Err(error) => Err(std::io::Error::other(error.to_string())),
            };
            let failed = bytes.is_err();
            if sender.send(bytes).await.is_err() || failed || !full {
                return;
            }
        }
    });
    let filename = format!("attachment; filename=\"job-{}-generations.csv\"", job.id);
    Ok((
        [
            (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
            (header::CONTENT_DISPOSITION, filename),
        ],
        Body::from_stream(ChannelStream(receiver)),
    )
        .into_response())
}

/// CSV text of an optional header and generation rows.
fn csv_bytes(header: Option<&[String]>, rows: &[GenerationRow]) -> Result<Bytes, csv::Error> {
    let mut writer = csv::Writer::from_writer(Vec::with_capacity(rows.len() * 160 + 256));
    if let Some(header) = header {
        writer.write_record(header)?;
    }
    for row in rows {
        let r = &row.record;
        let mut record = vec![
            row.trial.to_string(),
            r.generation.to_string(),
            r.best_fitness.to_string(),
            r.mean_fitness.to_string(),
            r.worst_fitness.to_string(),
            r.diversity.to_string(),
            r.mode.as_str().to_string(),
            r.p_c.to_string(),
            r.p_m.to_string(),
            r.sigma.to_string(),
            r.evaluations.to_string(),
        ];
        record.extend(r.best_genome.iter().map(|v| v.to_string()));
        writer.write_record(&record)?;
    }
    writer
        .into_inner()
        .map(Bytes::from)
        .map_err(|e| csv::Error::from(e.into_error()))
}

/// The receiving end of a channel as a body stream.
struct ChannelStream(tokio::sync::mpsc::Receiver<Result<Bytes, std::io::Error>>);

impl futures_core::Stream for ChannelStream {
    type Item = Result<Bytes, std::io::Error>;

    fn poll_next(
        mut self: std::pin::Pin<&mut Self>,
        context: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Self::Item>> {
        self.0.poll_recv(context)
    }
}
