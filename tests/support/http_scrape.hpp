// A Prometheus scrape for the tests: GET http://127.0.0.1:PORT/metrics over a plain socket
// (HTTP/1.0, the connection closes after the body), and the value of one sample in the text
// exposition format. Test support only.
#pragma once

#include <optional>
#include <string>

namespace clearcert::testing {

// The body of GET `path` on 127.0.0.1:`port`; throws std::runtime_error unless the status
// is 200.
std::string http_get(int port, const std::string& path = "/metrics");

// The value of the sample whose name-and-labels text is exactly `series` (e.g.
// `clearcert_x_total` or `clearcert_y_count{code="OK",method="SubmitResiduals"}`; labels as
// prometheus-cpp writes them, sorted by name); nullopt when it is not exposed.
std::optional<double> sample(const std::string& exposition, const std::string& series);

}  // namespace clearcert::testing
