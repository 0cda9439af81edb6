"""Sends a cassette's recorded requests to an OpenAI-compatible server, in order, and reports
seconds per call and prompt tokens per call (docs/llm.md, "Per-call time").

    python3 scripts/llm_call_times.py CASSETTE [--url http://127.0.0.1:8011/v1] [--first N]
        [--global-url URL]   # send the Global tier's calls to a second server

A request goes to `--url`, or to `--global-url` when it is the Global tier's (its prompt ends
with "Decision:"). Prints one line per call and a summary; compares each reply with the
recorded one. Standard library only.
"""

import argparse
import json
import statistics
import time
import urllib.request


def tier_of(request):
    text = "".join(m["content"] for m in request["messages"])
    return "global" if text.rstrip().endswith("Decision:") else "on_device"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cassette")
    ap.add_argument("--url", default="http://127.0.0.1:8011/v1")
    ap.add_argument("--global-url")
    ap.add_argument("--first", type=int, default=0, help="only the first N calls (0: all)")
    ap.add_argument("--json", help="write the per-call rows here")
    args = ap.parse_args()
    rows = [json.loads(line) for line in open(args.cassette)]
    calls = [r for r in rows if "request" in r]
    if args.first:
        calls = calls[: args.first]
    out = []
    for i, c in enumerate(calls):
        tier = tier_of(c["request"])
        url = (args.global_url if tier == "global" and args.global_url else args.url)
        body = json.dumps(c["request"]).encode()
        req = urllib.request.Request(url.rstrip("/") + "/chat/completions", data=body,
                                     headers={"Content-Type": "application/json"})
        t0 = time.perf_counter()
        with urllib.request.urlopen(req, timeout=300) as resp:
            reply = json.loads(resp.read())
        dt = time.perf_counter() - t0
        content = reply["choices"][0]["message"]["content"]
        usage = reply.get("usage", {})
        same = content == c.get("response", {}).get("content")
        out.append({"n": i, "tier": tier, "seconds": dt,
                    "prompt_tokens": usage.get("prompt_tokens"),
                    "completion_tokens": usage.get("completion_tokens"), "same_reply": same})
        print(f"{i:4} {tier:9} {dt:6.2f} s  {usage.get('prompt_tokens')} prompt tokens"
              f"{'' if same else '  (reply differs)'}", flush=True)
    secs = [r["seconds"] for r in out]
    toks = [r["prompt_tokens"] or 0 for r in out]
    print(f"calls {len(out)}  mean {statistics.mean(secs):.2f} s  median "
          f"{statistics.median(secs):.2f} s  max {max(secs):.2f} s  prompt tokens mean "
          f"{statistics.mean(toks):.0f} (min {min(toks)}, max {max(toks)})  same replies "
          f"{sum(r['same_reply'] for r in out)}/{len(out)}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
