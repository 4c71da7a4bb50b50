#!/usr/bin/python3
"""A scripted OpenAI-compatible server on 127.0.0.1 for skl's tests (standard library only).

    llm_server.py --script FILE --port 0 --port-file PATH [--log FILE]

Speaks POST /v1/chat/completions, POST /v1/embeddings (also without /v1) and GET /v1/models.
Port 0 picks a free port; once the server listens, the port is written to --port-file (atomically,
so a test can poll for the file). Every request is logged as one JSON line to --log (method, path,
the headers of interest, the JSON body, which step answered it) before it is answered, so a test
that reads the log after its call sees every attempt.

The script is a JSON list of steps, or an object:

    {"steps": [...],
     "default": {...},        # answers every request once the steps are used up (else 500)
     "api_key": "sk-test",    # optional: other Authorization headers get 401
     "models": ["m1"]}        # optional: other models get 404 model_not_found, like OpenAI

Steps are consumed in order, one per request of either endpoint; a step with "match" is taken out of
order by the first request whose last user message (or any embeddings input) contains that text,
and is skipped by the others. "repeat": N makes a step answer N requests.

Answers:
    {"content": "text"}                 # chat: every one of the n candidates is this text
    {"contents": ["a", "b"]}            # chat: one text per candidate
    {"echo": true}                      # chat: the last user message
    {"usage": {"prompt_tokens": 3, ...}} # else counted in words
    {"dim": 8}                          # embeddings: deterministic unit vectors from a hash of each input
Faults:
    {"fault": "delay", "seconds": 2, ...answer}   # wait, then answer
    {"fault": "status", "code": 429, "retry_after": 1, "message": "..."}   # 400 401 403 404 429 5xx
    {"fault": "reset"}                  # read the request, then close with a TCP RST
    {"fault": "close"}                  # read the request, then close without a byte (empty reply)
    {"fault": "truncated"}              # Content-Length larger than the body, then close
    {"fault": "invalid_json"}           # 200 application/json that is not JSON
    {"fault": "wrong_content_type"}     # 200 text/html page
    {"fault": "drip", "interval": 1}    # a valid answer, one byte per interval seconds
"""

import argparse
import hashlib
import http.server
import json
import math
import os
import socket
import socketserver
import struct
import sys
import threading
import time

REASONS = {400: "Bad Request", 401: "Unauthorized", 403: "Forbidden", 404: "Not Found",
           408: "Request Timeout", 409: "Conflict", 422: "Unprocessable Entity",
           429: "Too Many Requests", 500: "Internal Server Error", 502: "Bad Gateway",
           503: "Service Unavailable", 504: "Gateway Timeout"}

INTERESTING_HEADERS = ("authorization", "content-type", "accept", "user-agent", "expect")


class Script:
    def __init__(self, data):
        if isinstance(data, list):
            data = {"steps": data}
        self.steps = [dict(s) for s in data.get("steps", [])]
        for s in self.steps:
            s["_left"] = int(s.get("repeat", 1))
        self.default = data.get("default")
        self.api_key = data.get("api_key")
        self.models = data.get("models")
        self.lock = threading.Lock()
        self.seq = 0

    def take(self, text):
        """The step answering a request whose searchable text is `text`, and its index."""
        with self.lock:
            for i, s in enumerate(self.steps):
                if s["_left"] > 0 and "match" in s and s["match"] in text:
                    s["_left"] -= 1
                    return i, s
            for i, s in enumerate(self.steps):
                if s["_left"] > 0 and "match" not in s:
                    s["_left"] -= 1
                    return i, s
            return None, self.default

    def next_seq(self):
        with self.lock:
            self.seq += 1
            return self.seq


class Log:
    def __init__(self, path):
        self.path = path
        self.lock = threading.Lock()

    def write(self, entry):
        if not self.path:
            return
        with self.lock:
            with open(self.path, "a", encoding="utf-8") as f:
                f.write(json.dumps(entry, sort_keys=True) + "\n")
                f.flush()


def last_user_message(body):
    for m in reversed(body.get("messages") or []):
        if isinstance(m, dict) and m.get("role") == "user":
            c = m.get("content")
            return c if isinstance(c, str) else json.dumps(c)
    return ""


def embedding_inputs(body):
    inp = body.get("input")
    if isinstance(inp, str):
        return [inp]
    return [x if isinstance(x, str) else json.dumps(x) for x in (inp or [])]


def words(text):
    return len(text.split())


def vector_for(text, dim):
    """A deterministic unit vector of `dim` floats from SHA-256 of the text."""
    values = []
    counter = 0
    while len(values) < dim:
        digest = hashlib.sha256((str(counter) + ":" + text).encode("utf-8")).digest()
        for k in range(0, len(digest), 4):
            (u,) = struct.unpack(">I", digest[k:k + 4])
            values.append(u / 2**31 - 1.0)
        counter += 1
    values = values[:dim]
    norm = math.sqrt(sum(v * v for v in values)) or 1.0
    return [round(v / norm, 6) for v in values]


def error_body(message, type_, code=None, param=None):
    return {"error": {"message": message, "type": type_, "param": param, "code": code}}


class Handler(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server_version = "skl-llm-test-server/1"

    def log_message(self, fmt, *args):  # quiet: the JSON log is the record
        pass

    # --- plumbing ---------------------------------------------------------------------------

    def send_json(self, status, obj, extra_headers=None):
        data = json.dumps(obj).encode("utf-8")
        self.send_bytes(status, data, "application/json", extra_headers)

    def send_bytes(self, status, data, content_type, extra_headers=None):
        self.send_response(status, REASONS.get(status))
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(data)))
        for k, v in (extra_headers or {}).items():
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(data)
        self.wfile.flush()

    def drop(self, rst):
        """Closes the connection without an answer; with rst, the peer sees 'connection reset'."""
        self.close_connection = True
        try:
            if rst:
                self.connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                self.connection.close()
            else:
                self.connection.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass

    # --- requests ---------------------------------------------------------------------------

    def do_GET(self):
        path = self.path.split("?")[0]
        if path in ("/v1/models", "/models"):
            models = self.server.script.models or ["test-model"]
            self.send_json(200, {"object": "list", "data": [{"id": m, "object": "model"} for m in models]})
            return
        self.send_json(404, error_body("no such endpoint: " + path, "invalid_request_error"))

    def do_POST(self):
        length = int(self.headers.get("Content-Length") or 0)
        raw = self.rfile.read(length) if length > 0 else b""
        path = self.path.split("?")[0]
        endpoint = {"/v1/chat/completions": "chat", "/chat/completions": "chat",
                    "/v1/embeddings": "embeddings", "/embeddings": "embeddings"}.get(path)
        entry = {"seq": self.server.script.next_seq(), "method": "POST", "path": path,
                 "time": time.time(),
                 "headers": {h: self.headers[h] for h in INTERESTING_HEADERS if self.headers.get(h) is not None}}
        try:
            body = json.loads(raw.decode("utf-8")) if raw else None
            entry["body"] = body
        except (UnicodeDecodeError, json.JSONDecodeError):
            body = None
            entry["raw_body"] = raw.decode("utf-8", "replace")

        if endpoint is None:
            entry["answer"] = "no such endpoint"
            self.server.log.write(entry)
            self.send_json(404, error_body("no such endpoint: " + path, "invalid_request_error"))
            return
        if not isinstance(body, dict):
            entry["answer"] = "bad body"
            self.server.log.write(entry)
            self.send_json(400, error_body("the request body is not a JSON object", "invalid_request_error"))
            return

        script = self.server.script
        if script.api_key is not None and self.headers.get("Authorization") != "Bearer " + script.api_key:
            entry["answer"] = "status:401"
            self.server.log.write(entry)
            self.send_json(401, error_body("Incorrect API key provided.", "invalid_request_error",
                                           "invalid_api_key"))
            return
        model = body.get("model")
        if script.models is not None and model not in script.models:
            entry["answer"] = "status:404"
            self.server.log.write(entry)
            self.send_json(404, self.model_not_found(model))
            return

        text = last_user_message(body) if endpoint == "chat" else "\n".join(embedding_inputs(body))
        index, step = script.take(text)
        entry["step"] = index
        if step is None:
            entry["answer"] = "script exhausted"
            self.server.log.write(entry)
            self.send_json(500, error_body("llm_server: the script has no step left for this request",
                                           "server_error"))
            return
        fault = step.get("fault")
        entry["answer"] = "fault:" + fault if fault else "answer"
        self.server.log.write(entry)

        try:
            self.answer(endpoint, body, step, fault)
        except (BrokenPipeError, ConnectionResetError, OSError):
            self.close_connection = True  # the client gave up (timeout, interrupt): fine

    def model_not_found(self, model):
        return error_body("The model `%s` does not exist or you do not have access to it." % model,
                          "invalid_request_error", "model_not_found")

    def answer(self, endpoint, body, step, fault):
        if fault == "delay":
            time.sleep(float(step.get("seconds", 1)))
        elif fault == "status":
            code = int(step.get("code", 500))
            headers = {}
            if "retry_after" in step:
                headers["Retry-After"] = str(step["retry_after"])
            if code == 404:
                payload = self.model_not_found(body.get("model"))
            elif code == 401:
                payload = error_body(step.get("message", "Incorrect API key provided."),
                                     "invalid_request_error", "invalid_api_key")
            elif code == 403:
                payload = error_body(step.get("message", "You are not allowed to sample from this model."),
                                     "invalid_request_error", "unsupported_country_region_territory")
            elif code == 429:
                payload = error_body(step.get("message", "Rate limit reached for requests."),
                                     "requests", "rate_limit_exceeded")
            elif code == 400:
                payload = error_body(step.get("message", "Invalid request."), "invalid_request_error")
            else:
                payload = error_body(step.get("message", "The server had an error while processing your request."),
                                     "server_error")
            self.send_json(code, payload, headers)
            return
        elif fault == "reset":
            self.drop(rst=True)
            return
        elif fault == "close":
            self.drop(rst=False)
            return
        elif fault == "invalid_json":
            self.send_bytes(200, b'{"choices": [ this is not json', "application/json")
            return
        elif fault == "wrong_content_type":
            page = b"<html><body><h1>Welcome to nginx!</h1></body></html>"
            self.send_bytes(200, page, "text/html")
            return

        payload = json.dumps(self.chat_answer(body, step) if endpoint == "chat"
                             else self.embeddings_answer(body, step)).encode("utf-8")
        if fault == "truncated":
            self.close_connection = True
            self.send_response(200, "OK")
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload) + 100))
            self.end_headers()
            self.wfile.write(payload[: len(payload) // 2])
            self.wfile.flush()
            self.drop(rst=False)
        elif fault == "drip":
            interval = float(step.get("interval", 1))
            self.send_response(200, "OK")
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.flush()
            for i in range(len(payload)):
                self.wfile.write(payload[i:i + 1])
                self.wfile.flush()
                time.sleep(interval)
        else:
            self.send_bytes(200, payload, "application/json")

    def chat_answer(self, body, step):
        n = int(body.get("n") or 1)
        if "contents" in step:
            contents = list(step["contents"])
        elif step.get("echo"):
            contents = [last_user_message(body)] * n
        else:
            contents = [step.get("content", "ok")] * n
        prompt_words = sum(words(m.get("content") or "") for m in body.get("messages") or []
                           if isinstance(m, dict) and isinstance(m.get("content"), str))
        completion_words = sum(words(c) for c in contents)
        usage = step.get("usage", {"prompt_tokens": prompt_words, "completion_tokens": completion_words,
                                   "total_tokens": prompt_words + completion_words})
        return {
            "id": "chatcmpl-test", "object": "chat.completion", "created": int(time.time()),
            "model": body.get("model"),
            "choices": [{"index": i, "message": {"role": "assistant", "content": c}, "finish_reason": "stop"}
                        for i, c in enumerate(contents)],
            "usage": usage,
        }

    def embeddings_answer(self, body, step):
        dim = int(step.get("dim", 8))
        inputs = embedding_inputs(body)
        tokens = sum(words(t) for t in inputs)
        return {
            "object": "list", "model": body.get("model"),
            "data": [{"object": "embedding", "index": i, "embedding": vector_for(t, dim)}
                     for i, t in enumerate(inputs)],
            "usage": step.get("usage", {"prompt_tokens": tokens, "total_tokens": tokens}),
        }


class Server(socketserver.ThreadingMixIn, http.server.HTTPServer):
    daemon_threads = True
    allow_reuse_address = True


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--script", required=True)
    ap.add_argument("--port", type=int, default=0)
    ap.add_argument("--port-file")
    ap.add_argument("--log")
    args = ap.parse_args()

    with open(args.script, encoding="utf-8") as f:
        script = Script(json.load(f))
    server = Server(("127.0.0.1", args.port), Handler)
    server.script = script
    server.log = Log(args.log)
    port = server.server_address[1]
    if args.port_file:
        tmp = args.port_file + ".tmp"
        with open(tmp, "w") as f:
            f.write("%d\n" % port)
        os.replace(tmp, args.port_file)
    else:
        print(port, flush=True)
    try:
        server.serve_forever(poll_interval=0.05)
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
