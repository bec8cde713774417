"""Google's Gemini API through the ``google-genai`` SDK (or a proxy of it at ``base_url``):
images as inline data parts, a system turn as ``system_instruction``, the schema as
``response_json_schema`` in the subset Gemini reads (`gemini_schema`); the SDK's own retries off
(it retries nothing without retry options)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from aas_plan.vlm.base import Message, Reply, VLMClient, image_of, short, text_of, transport_failure
from aas_plan.vlm.retries import Failure, retry_after

#: The API version: the one Google AI Studio's structured outputs (``responseJsonSchema``) are on.
API_VERSION = "v1beta"


def gemini_schema(schema: Any) -> Any:
    """``schema`` in the part of JSON Schema Gemini's ``response_json_schema`` documents: no
    ``$schema`` (the endpoint refuses it), ``const`` as a one-value ``enum`` (a fixed list as
    one ``enum`` per place, its length pinned), no ``items: false`` where the length is pinned.
    The same replies are allowed; the strict parser still judges them."""
    if isinstance(schema, list):
        return [gemini_schema(x) for x in schema]
    if not isinstance(schema, dict):
        return schema
    out: dict[str, Any] = {}
    for key, value in schema.items():
        if key == "$schema":
            continue
        if key == "const" and isinstance(value, list):
            out.update(type="array", prefixItems=[{"enum": [x]} for x in value])
            out.update(minItems=len(value), maxItems=len(value))
        elif key == "const":
            out["enum"] = [value]
        elif key == "items" and value is False and "maxItems" in schema and "prefixItems" in schema:
            continue
        else:
            out[key] = gemini_schema(value)
    return out


class GeminiClient(VLMClient):
    """``gemini:MODEL``."""

    provider = "gemini"
    default_host = "generativelanguage.googleapis.com"

    def __init__(self, model: str, *, api_key: str, **options: Any) -> None:
        super().__init__(model, **options)
        from google import genai  # lazily: only a client built needs the SDK
        from google.genai import types

        http = types.HttpOptions(
            base_url=self.base_url, api_version=API_VERSION, timeout=int(self.timeout * 1000)
        )
        self._sdk = genai.Client(api_key=api_key, vertexai=False, http_options=http)
        self._scrub: Callable[[str], str] = lambda text: text.replace(api_key, "***") if api_key else text

    def _contents(self, messages: list[Message]) -> tuple[Any, list[Any]]:
        """The system instruction (or None) and the turns, as the SDK's types."""
        from google.genai import types

        system: list[str] = []
        turns: list[Any] = []
        for message in messages:
            parts = message.get("content", [])
            if message["role"] == "system":
                system += [text_of(p) for p in parts]
                continue
            made = []
            for part in parts:
                if part.get("type") == "image":
                    data, mime = image_of(part)
                    made.append(types.Part.from_bytes(data=data, mime_type=mime))
                else:
                    made.append(types.Part.from_text(text=text_of(part)))
            role = "model" if message["role"] == "assistant" else "user"
            turns.append(types.Content(role=role, parts=made))
        return ("\n\n".join(system) if system else None), turns

    def _send(self, messages: list[Message], schema: dict[str, Any] | None) -> Reply:
        from google.genai import types

        system, turns = self._contents(messages)
        config = types.GenerateContentConfig(system_instruction=system)
        if schema is not None:
            config.response_mime_type = "application/json"
            config.response_json_schema = gemini_schema(schema)
        done = self._sdk.models.generate_content(model=self.model, contents=turns, config=config)
        usage = done.usage_metadata
        return done.text or "", {
            "prompt_tokens": (usage.prompt_token_count or 0) if usage else 0,
            "completion_tokens": (usage.candidates_token_count or 0) if usage else 0,
        }

    def _failure(self, err: Exception) -> Failure | None:
        from google.genai import errors

        if isinstance(err, errors.APIError):
            headers = getattr(err.response, "headers", None)
            return Failure(
                "status",
                status=int(err.code) if err.code else None,
                retry_after=retry_after(dict(headers) if headers is not None else None),
                detail=self._scrub(short(str(err.message or err.status or ""))),
            )
        return transport_failure(err)
