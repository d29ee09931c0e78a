"""The project's own PyTorch implementation of the HaPTIC network, written from SPEC.md §1.

Modules carry the official state_dict key names (backbone.*, mano_head.*), so `state_dict()`
saves straight into the engine's safetensors. `build(cfg, seed)` makes a random-weight model
of any size; `forward(model, img, orig_img)` returns the outputs under the names of
`haptic forward`.

One deliberate departure from the SPEC text: full_cam_t = (s, tx, aux), the first two entries of
pred_cam and the depth, as the official implementation computes it (its recorded outputs in
../shared/fixtures/tiny_io.npz hold exactly that); SPEC §1 writes (tx, ty, aux).
"""
import math

import torch
from torch import nn


class Cfg:
    def __init__(self, vit_dim, vit_depth, vit_heads, vit_mlp, dim, depth, heads, dim_head,
                 mlp_dim, B, T, npose=96, nbetas=10, aux_dim=1, pos_table_len=30,
                 num_frames=8, patch=16, pad=2, image_size=256, img_w=192,
                 focal_length=5000.0):
        self.__dict__.update(locals())
        del self.__dict__["self"]

    def grid(self):
        gh = (self.image_size + 2 * self.pad - self.patch) // self.patch + 1
        gw = (self.img_w + 2 * self.pad - self.patch) // self.patch + 1
        return gh, gw

    def haptic_config(self):
        vit = {"embed_dim": self.vit_dim, "depth": self.vit_depth, "num_heads": self.vit_heads,
               "mlp_dim": self.vit_mlp, "patch": self.patch, "pad": self.pad,
               "img_h": self.image_size, "img_w": self.img_w,
               "crop_col0": (self.image_size - self.img_w) // 2, "ln_eps": 1e-6}
        dec = {"dim": self.dim, "depth": self.depth, "heads": self.heads,
               "dim_head": self.dim_head, "mlp_dim": self.mlp_dim, "context_dim": self.vit_dim,
               "num_frames": self.num_frames, "pos_table_len": self.pos_table_len,
               "npose": self.npose, "nbetas": self.nbetas, "ncam": 3, "aux_dim": self.aux_dim,
               "ln_eps": 1e-5}
        return vit, dec


# ---- ViT ------------------------------------------------------------------------------------

class PatchEmbed(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.proj = nn.Conv2d(3, c.vit_dim, c.patch, stride=c.patch, padding=c.pad)


class Attention(nn.Module):
    def __init__(self, dim, heads):
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x):
        n, l, c = x.shape
        dh = c // self.heads
        q, k, v = self.qkv(x).reshape(n, l, 3, self.heads, dh).permute(2, 0, 3, 1, 4)
        a = ((q * dh ** -0.5) @ k.transpose(-2, -1)).softmax(-1)
        return self.proj((a @ v).transpose(1, 2).reshape(n, l, c))


class Mlp(nn.Module):
    def __init__(self, dim, hidden):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x):
        return self.fc2(nn.functional.gelu(self.fc1(x)))  # exact erf form


class Block(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.norm1 = nn.LayerNorm(c.vit_dim, eps=1e-6)
        self.attn = Attention(c.vit_dim, c.vit_heads)
        self.norm2 = nn.LayerNorm(c.vit_dim, eps=1e-6)
        self.mlp = Mlp(c.vit_dim, c.vit_mlp)

    def forward(self, x):
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


class ViT(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        gh, gw = c.grid()
        self.patch_embed = PatchEmbed(c)
        self.pos_embed = nn.Parameter(torch.zeros(1, gh * gw + 1, c.vit_dim))
        self.blocks = nn.ModuleList([Block(c) for _ in range(c.vit_depth)])
        self.last_norm = nn.LayerNorm(c.vit_dim, eps=1e-6)

    def forward(self, x):
        c = self.c
        col0 = (c.image_size - c.img_w) // 2
        x = x[:, :, :, col0:col0 + c.img_w]  # the slice comes before the zero padding
        x = self.patch_embed.proj(x)          # (n, C, gh, gw)
        n, C, gh, gw = x.shape
        x = x.flatten(2).transpose(1, 2)      # row-major tokens
        x = x + self.pos_embed[:, 1:] + self.pos_embed[:, :1]
        for b in self.blocks:
            x = b(x)
        x = self.last_norm(x)
        return x.transpose(1, 2).reshape(n, C, gh, gw)


# ---- decoder --------------------------------------------------------------------------------

class PreNorm(nn.Module):
    def __init__(self, dim, fn):
        super().__init__()
        self.norm = nn.LayerNorm(dim, eps=1e-5)
        self.fn = fn

    def forward(self, x, *ctx):
        return self.fn(self.norm(x), *ctx)


def heads_attention(q, k, v, heads):
    """q (S, Lq, H*dh), k, v (S, Lk, H*dh) -> (S, Lq, H*dh), heads head-major."""
    s, lq, inner = q.shape
    dh = inner // heads
    split = lambda t: t.reshape(s, t.shape[1], heads, dh).transpose(1, 2)
    a = (split(q) @ split(k).transpose(-2, -1) * dh ** -0.5).softmax(-1)
    return (a @ split(v)).transpose(1, 2).reshape(s, lq, inner)


class SelfAttention(nn.Module):
    def __init__(self, dim, heads, dim_head):
        super().__init__()
        self.heads = heads
        inner = heads * dim_head
        self.to_qkv = nn.Linear(dim, 3 * inner, bias=False)
        self.to_out = nn.Sequential(nn.Linear(inner, dim), nn.Dropout(0.0))

    def forward(self, x):
        q, k, v = self.to_qkv(x).chunk(3, dim=-1)
        return self.to_out(heads_attention(q, k, v, self.heads))


class CrossAttention(nn.Module):
    def __init__(self, dim, heads, dim_head, context_dim):
        super().__init__()
        self.heads = heads
        inner = heads * dim_head
        self.to_q = nn.Linear(dim, inner, bias=False)
        self.to_kv = nn.Linear(context_dim, 2 * inner, bias=False)
        self.to_out = nn.Sequential(nn.Linear(inner, dim), nn.Dropout(0.0))

    def forward(self, x, ctx):
        k, v = self.to_kv(ctx).chunk(2, dim=-1)
        return self.to_out(heads_attention(self.to_q(x), k, v, self.heads))


class FeedForward(nn.Module):
    def __init__(self, dim, hidden):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(dim, hidden), nn.GELU(), nn.Dropout(0.0),
                                 nn.Linear(hidden, dim), nn.Dropout(0.0))

    def forward(self, x):
        return self.net(x)


class FrameEncoding(nn.Module):
    def __init__(self, c):
        super().__init__()
        half = c.dim // 2
        # float32 arithmetic, as the released table was made; sin half then cos half.
        t = torch.arange(c.pos_table_len, dtype=torch.float32)[:, None]
        w = torch.pow(torch.tensor(10000.0), -torch.arange(half, dtype=torch.float32) / half)
        self.register_buffer("pos_table", torch.cat([torch.sin(t * w), torch.cos(t * w)], 1)[None])


class Transformer(nn.Module):
    def __init__(self, c):
        super().__init__()
        D, H, dh = c.dim, c.heads, c.dim_head
        self.layers = nn.ModuleList([nn.ModuleList([
            PreNorm(D, SelfAttention(D, H, dh)),
            PreNorm(D, CrossAttention(D, H, dh, c.vit_dim)),
            PreNorm(D, FeedForward(D, c.mlp_dim))]) for _ in range(c.depth)])
        self.cross_view_layers = nn.ModuleList(
            [nn.ModuleList([PreNorm(D, SelfAttention(D, H, dh))]) for _ in range(c.depth)])
        self.global_layers = nn.ModuleList(
            [nn.ModuleList([PreNorm(D, CrossAttention(D, H, dh, c.vit_dim))])
             for _ in range(c.depth)])
        self.pos_enc_f = FrameEncoding(c)

    def forward(self, x, crop, full, B, T):
        # x (N, 1, D); crop, full (N, L, C)
        N, _, D = x.shape
        pe = self.pos_enc_f.pos_table[:, :T].to(x.dtype)
        for i in range(len(self.layers)):
            sa, ca, ff = self.layers[i]
            x = x + sa(x)                    # one token per frame
            x = x + ca(x, crop)
            xv = x.reshape(B, T, D)          # the T frames of each clip
            xv = xv + self.cross_view_layers[i][0].fn(self.cross_view_layers[i][0].norm(xv + pe))
            x = xv.reshape(N, 1, D)
            x = x + self.global_layers[i][0](x, full)
            x = x + ff(x)
        return x


class DecoderVid(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.to_token_embedding = nn.Linear(1, c.dim)
        self.pos_embedding = nn.Parameter(torch.zeros(1, 1, c.dim))
        self.transformer = Transformer(c)

    def forward(self, crop, full, B, T):
        N = crop.shape[0]
        token = torch.zeros(N, 1, 1, dtype=crop.dtype, device=crop.device)
        x = self.to_token_embedding(token) + self.pos_embedding[:, :1]
        return self.transformer(x, crop, full, B, T)[:, 0]


class ManoHead(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.transformer = DecoderVid(c)
        self.decpose = nn.Linear(c.dim, c.npose)
        self.decshape = nn.Linear(c.dim, c.nbetas)
        self.deccam = nn.Linear(c.dim, 3)
        self.decaux = nn.Linear(c.dim, c.aux_dim)
        self.register_buffer("init_hand_pose", torch.zeros(1, c.npose))
        self.register_buffer("init_betas", torch.zeros(1, c.nbetas))
        self.register_buffer("init_cam", torch.zeros(1, 3))
        self.register_buffer("init_aux", torch.zeros(1, c.aux_dim))


class Model(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        self.backbone = ViT(c)
        self.mano_head = ManoHead(c)


def rot6d_to_matrix(a):
    """(..., 6) -> (..., 3, 3) with columns b1, b2, b3."""
    u, v = a[..., 0:3], a[..., 3:6]
    b1 = u / u.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    w = v - (b1 * v).sum(-1, keepdim=True) * b1
    b2 = w / w.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


@torch.no_grad()
def forward(model, img, orig_img):
    """img, orig_img: (B, T, 3, S, S) tensors in the model's dtype."""
    c = model.c
    B, T = img.shape[:2]
    N = B * T
    S = img.shape[-1]
    both = torch.cat([img.reshape(N, 3, S, S), orig_img.reshape(N, 3, S, S)])
    feat = model.backbone(both)                                # (2N, C, gh, gw)
    tokens = feat.flatten(2).transpose(1, 2)
    h = model.mano_head
    tok = h.transformer(tokens[:N], tokens[N:], B, T)
    pose6d = h.decpose(tok) + h.init_hand_pose
    betas = h.decshape(tok) + h.init_betas
    cam = h.deccam(tok) + h.init_cam
    aux = h.decaux(tok) + h.init_aux
    R = rot6d_to_matrix(pose6d.reshape(N, -1, 6))
    s, tx, ty = cam[:, 0], cam[:, 1], cam[:, 2]
    tz = 2 * c.focal_length / (c.image_size * s + 1e-9)
    return {
        "feat_crop": feat[:N], "feat_full": feat[N:], "token_out": tok,
        "pred_hand_pose_6d": pose6d, "global_orient": R[:, :1], "hand_pose": R[:, 1:],
        "betas": betas, "pred_cam": cam, "pred_depth": aux,
        "pred_cam_t": torch.stack([tx, ty, tz], -1),
        "full_cam_t": torch.cat([cam[:, :2], aux[:, :1]], -1),
    }


@torch.no_grad()
def build(c, seed):
    """A random-weight model in float32; unit-gain weights so every path matters."""
    g = torch.Generator().manual_seed(seed)
    m = Model(c)
    randn = lambda *s: torch.randn(*s, generator=g)
    for name, p in m.named_parameters():
        if name.endswith("norm.weight") or ".norm1.weight" in name or ".norm2.weight" in name:
            p.copy_(1 + 0.1 * randn(p.shape))
        elif p.dim() == 1:
            p.copy_(0.1 * randn(p.shape))
        elif name.endswith("pos_embed"):
            p.copy_(0.5 * randn(p.shape))
        elif name.endswith("pos_embedding"):
            p.copy_(randn(p.shape))
        else:
            fan_in = p[0].numel()
            p.copy_(randn(p.shape) / math.sqrt(fan_in))
    # Shrink the first residual streams so the first LayerNorms (eps 1e-6 in the ViT, 1e-5 in
    # the decoder) see a variance near their eps: a wrong eps then shows far above noise.
    m.backbone.patch_embed.proj.weight.mul_(1e-3)
    m.backbone.patch_embed.proj.bias.mul_(1e-3)
    m.backbone.pos_embed.mul_(1e-3)
    h = m.mano_head
    h.transformer.to_token_embedding.bias.mul_(3e-3)
    h.transformer.pos_embedding.mul_(3e-3)
    h.deccam.weight.mul_(0.1)  # keep s near the positive init scale
    h.init_hand_pose.copy_(randn(h.init_hand_pose.shape))
    h.init_betas.copy_(0.5 * randn(h.init_betas.shape))
    h.init_cam.copy_(torch.tensor([[0.9, 0.0, 0.0]]))
    return m


def random_images(c, seed):
    g = torch.Generator().manual_seed(seed)
    shape = (c.B, c.T, 3, c.image_size, c.image_size)
    return torch.randn(shape, generator=g), torch.randn(shape, generator=g)
