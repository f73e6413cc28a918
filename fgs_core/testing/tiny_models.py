"""Tiny randomly initialised transformers models saved to a directory, for testing the real
loading code of model-backed plugins without downloading weights. They claim no accuracy.

Needs torch, transformers and tokenizers (``pip install 'forecast-gs[vision]'``); imported
only when called.
"""

from __future__ import annotations

import os

__all__ = ["char_clip_vocab", "save_tiny_clip", "save_tiny_sam"]


def char_clip_vocab(first: tuple[str, str] = ("<|startoftext|>", "<|endoftext|>")) -> dict[str, int]:
    """A byte-level CLIP vocabulary with no merges: every character is a token (``first`` get
    ids 0 and 1)."""
    from tokenizers import pre_tokenizers

    vocab = {first[0]: 0, first[1]: 1}
    chars = sorted(pre_tokenizers.ByteLevel.alphabet())
    for c in chars:
        vocab[c] = len(vocab)
    for c in chars:
        vocab[c + "</w>"] = len(vocab)
    return vocab


def save_tiny_clip(directory: str | os.PathLike, layers: int = 1, seed: int = 0):
    """Save a CLIP model (32-d towers, ``layers`` layers, 32x32 images) and its tokenizer into
    ``directory``; returns the model."""
    import torch
    from transformers import CLIPConfig, CLIPModel, CLIPTokenizer

    vocab = char_clip_vocab()
    CLIPTokenizer(vocab=vocab, merges=[]).save_pretrained(directory)
    torch.manual_seed(seed)
    cfg = CLIPConfig(
        text_config=dict(vocab_size=len(vocab), hidden_size=32, intermediate_size=64, num_hidden_layers=layers,
                         num_attention_heads=2, max_position_embeddings=40, bos_token_id=0, eos_token_id=1, pad_token_id=1),
        vision_config=dict(hidden_size=32, intermediate_size=64, num_hidden_layers=layers, num_attention_heads=2,
                           image_size=32, patch_size=8),
        projection_dim=24,
    )
    model = CLIPModel(cfg).eval()
    model.save_pretrained(directory)
    return model


def save_tiny_sam(directory: str | os.PathLike, seed: int = 0):
    """Save a SAM model (a one-layer 32-d image encoder on 64x64 images, 16x16 low-resolution
    masks) and its processor into ``directory``; returns the model."""
    import torch
    from transformers import SamConfig, SamImageProcessor, SamModel, SamProcessor

    torch.manual_seed(seed)
    cfg = SamConfig(
        vision_config=dict(hidden_size=32, output_channels=16, num_hidden_layers=1, num_attention_heads=2, image_size=64,
                           patch_size=16, window_size=2, global_attn_indexes=[0], num_pos_feats=8, mlp_dim=64),
        prompt_encoder_config=dict(hidden_size=16, image_size=64, patch_size=16, mask_input_channels=4),
        mask_decoder_config=dict(hidden_size=16, mlp_dim=32, num_hidden_layers=1, num_attention_heads=2, iou_head_hidden_dim=16),
    )
    model = SamModel(cfg).eval()
    model.save_pretrained(directory)
    SamProcessor(image_processor=SamImageProcessor(size={"longest_edge": 64}, pad_size={"height": 64, "width": 64},
                                                   mask_size={"longest_edge": 16}, mask_pad_size={"height": 16, "width": 16})).save_pretrained(directory)
    return model
